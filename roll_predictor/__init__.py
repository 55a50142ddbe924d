"""roll_predictor: real-time rollover prediction for heavy trucks (ROS 2 Jazzy, Python).

The core modules (vehicle, model, discrete, measurement, estimator, prediction, warning, plant)
are plain numpy/scipy/filterpy and never import rclpy; the ROS shell lives in
``roll_predictor.ros`` and rosbag I/O in ``roll_predictor.bag``.
"""

__version__ = "0.1.0"
