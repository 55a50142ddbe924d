"""What comes next: the horizon, what it keeps of the recent past, the warning (last stage).

* :mod:`.horizon`: the held-steer horizon of the 3-DOF model: LTR, time to rollover,
  exceedance probability.
* :mod:`.axle_tyres`: effective axle tyre characteristics learned from the filter's tyre-force
  disturbances.
* :mod:`.anchor`: what the horizon keeps from the truck's recent past (model residual, axle
  grip).
* :mod:`.warning`: warning levels from predictions, with hysteresis and a minimum hold.

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.kernels,
roll_predictor.ranges
"""
