"""ROS 2 shell of roll_predictor: the node, message conversions, diagnostics, parameters.

Only this subpackage imports rclpy and ROS messages; the core it wraps is
:class:`roll_predictor.pipeline.RollPipeline`.

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.learning,
roll_predictor.prediction, roll_predictor.ranges, roll_predictor.inputs, roll_predictor.pipeline,
roll_predictor.configs, roll_predictor.params, roll_predictor.message_values
"""
