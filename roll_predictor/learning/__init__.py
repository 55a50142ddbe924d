"""What the truck is: the learner of its roll parameters while driving (third stage).

* :mod:`.roll_adaptation`: the roll-gradient learner of the configured truck (roll moment arm,
  roll stiffness and damping) from the band-passed roll response.
* :mod:`.gated_signals`: the band-passed signals it learns from and their excitation gate.
* :mod:`.settings`: the learning settings (``load_estimation.*``).
* :mod:`.adaptation`: the learner's feedback into the filter: the learned vehicle and the
  filter rebuild.

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.ranges
"""
