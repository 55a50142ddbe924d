"""Rosbag2 in and out: simulated bags, replay through the node or the core, evaluation.

* :mod:`.io` (the only module importing rosbags): write a simulation as a bag, read messages,
  truth and topic lists back, record outputs.
* :mod:`.plan`: which bag topics feed which node input (remaps, types, missing inputs) and
  the node parameters of a replay.
* :mod:`.csvout`: the replay CSV (one row per filter step), shared by both replay paths.
* :mod:`.fast`: the bag fed straight to :class:`roll_predictor.pipeline.RollPipeline`.
* :mod:`.cdr`: the fast path's Imu and Float64 decoded from their CDR bytes (rosbags for the rest).
* :mod:`.replay`: the real ``roll_predictor`` node in-process under sim time (rclpy).
* :mod:`.evaluate`: metrics against the truth, summaries, parallel evaluation of many bags.
* :mod:`.progress`: the progress bar (or plain lines) on stderr.

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.learning,
roll_predictor.prediction, roll_predictor.ranges, roll_predictor.pipeline,
roll_predictor.configs, roll_predictor.params, roll_predictor.offline,
roll_predictor.message_values, roll_predictor.plots, roll_predictor.ros
"""
