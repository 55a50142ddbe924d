"""Compiled kernels of the hot arithmetic, shared by the node and every offline path.

* :mod:`.compiler`: numba when it is installed (``@njit(cache=True)``, a writable cache
  directory found for an installed package), otherwise the same functions run as plain
  Python/numpy; :func:`.compiler.warm_up` compiles or loads them ahead of the first message.
* :mod:`.kalman`: the filter's predict and its gated update in Joseph form (any state and
  measurement size).
* :mod:`.horizon`: the nonlinear ('anchored') horizon's loop and the spread of the horizon's
  outputs.
* :mod:`.axles`: the axle characteristics learned from the filter's tyre forces.
* :mod:`.imu`: the IMU channels' measurement model (predicted values, Jacobian, innovation).

Each kernel is a pure function of arrays and floats (no objects), so the callers keep their
interfaces and only hand over their arithmetic.

May import: nothing of roll_predictor
"""
