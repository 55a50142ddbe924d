"""The IMU channels' measurement model: predicted values, Jacobian and innovation of one sample.

The arithmetic of :mod:`roll_predictor.estimation.measurement` (its docstring has the model),
on codes instead of names: channels :data:`YAW_RATE`, :data:`ROLL_RATE`,
:data:`LATERAL_ACCEL` (``codes`` (m,), int64), mountings :data:`BODY`, :data:`CHASSIS`,
:data:`GRAVITY_COMPENSATED` (``kind``). ``rows`` packs the model's output rows at the current
speed as (2, n) ``[a_y row, roll acceleration row]`` and ``feeds`` their steer columns (2,);
``bank`` is the road bank's index in the state (its rate follows), -1 for a level road.
"""

from __future__ import annotations

import math

import numpy as np

from .compiler import kernel, on_warm_up

#: Channel codes, in the order of :data:`roll_predictor.estimation.measurement.CHANNELS`.
YAW_RATE, ROLL_RATE, LATERAL_ACCEL = 0, 1, 2
#: Mounting codes, in the order of :class:`roll_predictor.estimation.measurement.Mounting`.
BODY, CHASSIS, GRAVITY_COMPENSATED = 0, 1, 2


@kernel
def channels(codes, kind, lever_arm, gravity, x, delta, rows, feeds, bank):
    """Predicted channels (biases excluded) and their Jacobian (m x n) at state ``x``."""
    m, n = codes.shape[0], x.shape[0]
    values = np.empty(m)
    jac = np.zeros((m, n))
    ay_row, roll_row = rows[0], rows[1]
    for i in range(m):
        code = codes[i]
        if code == YAW_RATE:
            if kind == CHASSIS:
                jac[i, 1] = 1.0
                values[i] = x[1]
            else:
                c, s = math.cos(x[3]), math.sin(x[3])
                jac[i, 1] = c
                jac[i, 3] = -x[1] * s
                values[i] = x[1] * c
        elif code == ROLL_RATE:
            jac[i, 2] = 1.0
            values[i] = x[2]
            if bank >= 0:
                jac[i, bank + 1] = 1.0
                values[i] += x[bank + 1]
        else:
            ay = ay_row @ x + feeds[0] * delta
            theta = x[bank] if bank >= 0 else 0.0
            if kind == CHASSIS:
                jac[i] = ay_row
                if bank >= 0:
                    jac[i, bank] += gravity * math.cos(theta)
                values[i] = ay + gravity * math.sin(theta)
                continue
            phi = x[3]
            c, s = math.cos(phi), math.sin(phi)
            roll_acc = roll_row @ x + feeds[1] * delta
            value = ay * c - lever_arm * roll_acc
            jac[i] = c * ay_row - lever_arm * roll_row
            jac[i, 3] -= ay * s
            if kind == BODY:
                tilt = phi + theta
                value += gravity * math.sin(tilt)
                jac[i, 3] += gravity * math.cos(tilt)
                if bank >= 0:
                    jac[i, bank] += gravity * math.cos(tilt)
            values[i] = value
    return values, jac


@kernel
def innovation(codes, biases, kind, lever_arm, gravity, x, delta, rows, feeds, bank, measured):
    """Innovation (m,), Jacobian (m x n, bias columns set) and noise variances (m,) of a sample.

    ``measured`` (2 m,) holds the channels' values, then their standard deviations; the
    innovation is ``value - (channel + bias)``, ``biases`` (m,) the state indices of the
    channels' sensor biases.
    """
    m = codes.shape[0]
    values, jac = channels(codes, kind, lever_arm, gravity, x, delta, rows, feeds, bank)
    y = np.empty(m)
    var = np.empty(m)
    for i in range(m):
        jac[i, biases[i]] = 1.0
        y[i] = measured[i] - (values[i] + x[biases[i]])
        var[i] = measured[m + i] * measured[m + i]
    return y, jac, var


@on_warm_up
def _examples() -> None:
    for n, m in ((11, 3), (10, 2), (4, 1)):
        codes = np.arange(m, dtype=np.int64)
        rows = np.ones((2, n))
        channels(codes, BODY, 0.3, 9.81, np.zeros(n), 0.0, rows, np.ones(2), 6)
        innovation(codes, codes, BODY, 0.3, 9.81, np.zeros(n), 0.0, rows, np.ones(2), 6,
                   np.ones(2 * m))
