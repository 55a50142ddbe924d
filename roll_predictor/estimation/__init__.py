"""The estimate: the Kalman filter and what keeps it honest (second stage of the data path).

* :mod:`.estimator`: the filterpy Kalman filter for side slip, yaw rate, roll rate, roll angle,
  sensor biases and tyre-force disturbances on the discretised model, with its gate.
* :mod:`.measurement`: what the IMU's channels mean in state terms (mounting, lever arm,
  specific force with gravity).
* :mod:`.plausibility`: the physical ranges an input must lie in.
* :mod:`.divergence`: the guard against states no driving truck can produce.
* :mod:`.steering_coast`: following the IMU while the steering is unknown.
* :mod:`.input_delay`: the delay line that aligns late CAN inputs with the IMU's stamps.
* :mod:`.imu_pitch`: the IMU's pitch (grade, mount tilt) that mixes yaw rate into the roll gyro.
* :mod:`.estimate`: one step's estimate (state, covariance, bank, a_y) as the later stages read it.

May import: roll_predictor.model, roll_predictor.kernels, roll_predictor.ranges
"""
