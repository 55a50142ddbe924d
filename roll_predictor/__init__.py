"""roll_predictor: real-time rollover prediction for heavy trucks (ROS 2 Jazzy, Python).

The core modules (vehicle, model, discrete, measurement, estimator, prediction, warning, plant)
are plain numpy/scipy/filterpy and never import rclpy; the ROS shell lives in
``roll_predictor.ros`` and rosbag I/O in ``roll_predictor.bag``.
"""

import os

# The core does many small matrix products per step; a threaded BLAS only adds contention on
# small matrices (about 10x slower under load on two cores). Set before numpy is first imported
# through this package; an explicit user setting wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"
