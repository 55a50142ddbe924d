"""ROS 2 shell of roll_predictor: the node, message conversions, diagnostics, parameters.

Only this subpackage imports rclpy and ROS messages; the core it wraps is
:class:`roll_predictor.pipeline.RollPipeline`.
"""
