"""The obvious alternatives to the Kalman filter's roll estimate, for honest comparisons.

Each takes the sensor channels of a run (``imu``, ``steering``, ``speed_sensor`` mappings of
arrays, as :class:`roll_predictor.plant.SimulationResult` has them) and returns the roll angle
[rad] at the IMU stamps:

``kinematic_roll``
    ``asin((a_y,meas - V r) / g)``, low-pass filtered: a level road's specific force minus the
    centripetal part is gravity's share, ``g sin(phi)``. Sensitive to side-slip rate, bank and
    accelerometer bias.
``calibrated_kinematic_roll``
    the same with the accelerometer offset removed, ``asin((a_y,meas - V r - b) / g)``: ``b``
    from the first standstill of the run (:func:`standstill_offset`, the truck assumed to
    stand level) or, without one, from a bias estimate given per sample (the filter's bias
    state). What the sensor alone gives once calibrated; the estimate should never be worse.
``quasi_static_roll``
    the steady roll of the model for the measured specific force: with
    ``acc_y = a_y + g phi`` and ``phi = m_s h_s a_y / (K_phi - m_s g h_s)`` it is
    ``phi = m_s h_s acc_y / K_phi``. Ignores roll dynamics.
``open_loop_roll``
    the discretised linear 3-DOF model driven by the measured steering and speed alone,
    no measurement update.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model.discrete import DiscreteModelCache
from ..model.vehicle import GRAVITY, VehicleParams
from ..model.yaw_roll import PHI, continuous_matrices


def _held(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Latest sample at or before each ``at`` (the first sample before it)."""
    idx = np.clip(np.searchsorted(times, at, side="right") - 1, 0, len(values) - 1)
    return np.asarray(values, dtype=float)[idx]


def low_pass(t: np.ndarray, x: np.ndarray, time_constant: float) -> np.ndarray:
    """First-order low-pass filter of samples ``x`` at times ``t`` [s] (exact per step)."""
    out = np.empty(len(x))
    acc = float(x[0])
    for i in range(len(x)):
        if i:
            alpha = 1.0 - math.exp(-(t[i] - t[i - 1]) / time_constant)
            acc += alpha * (x[i] - acc)
        out[i] = acc
    return out


def kinematic_roll(result: Any, time_constant: float = 0.3) -> np.ndarray:
    """Roll [rad] from ``asin((acc_y - V gyro_z) / g)`` low-passed with ``time_constant`` [s]."""
    return _kinematic(result, 0.0, time_constant)


def _kinematic(result: Any, offset: np.ndarray | float, time_constant: float) -> np.ndarray:
    imu = result.imu
    t = np.asarray(imu["t"], dtype=float)
    speed = _held(result.speed_sensor["t"], result.speed_sensor["speed"], t)
    raw = np.arcsin(np.clip((imu["acc_y"] - speed * imu["gyro_z"] - offset) / GRAVITY,
                            -1.0, 1.0))
    return low_pass(t, raw, time_constant)


def standstill_offset(result: Any, min_duration: float = 1.0, max_speed: float = 0.2,
                      max_yaw_rate: float = 0.01) -> float | None:
    """Mean lateral specific force [m/s²] over the first standstill, None if there is none.

    Standstill: measured |speed| <= ``max_speed`` [m/s] and |gyro_z| <= ``max_yaw_rate``
    [rad/s] for at least ``min_duration`` [s] without a break.
    """
    imu = result.imu
    t = np.asarray(imu["t"], dtype=float)
    speed = _held(result.speed_sensor["t"], result.speed_sensor["speed"], t)
    still = (np.abs(speed) <= max_speed) & (np.abs(imu["gyro_z"]) <= max_yaw_rate)
    start = None
    for i, flag in enumerate(still):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if t[i - 1] - t[start] >= min_duration:
                return float(np.mean(imu["acc_y"][start:i]))
            start = None
    if start is not None and t[-1] - t[start] >= min_duration:
        return float(np.mean(imu["acc_y"][start:]))
    return None


def calibrated_kinematic_roll(result: Any, bias: np.ndarray | None = None,
                              time_constant: float = 0.3) -> np.ndarray:
    """Roll [rad] ``asin((acc_y - V gyro_z - b) / g)``, low-passed with ``time_constant`` [s].

    ``b`` [m/s²] is :func:`standstill_offset` when the run has a standstill, else ``bias``
    (per IMU sample, NaN entries held from the last finite one, 0 before the first); with
    neither it is 0 (the plain kinematic roll).
    """
    imu = result.imu
    t = np.asarray(imu["t"], dtype=float)
    offset = standstill_offset(result)
    if offset is not None:
        b = np.full(t.shape, offset)
    elif bias is not None:
        b = _hold_finite(np.asarray(bias, dtype=float))
    else:
        b = np.zeros(t.shape)
    return _kinematic(result, b, time_constant)


def _hold_finite(x: np.ndarray) -> np.ndarray:
    """``x`` with NaN entries replaced by the last finite value before them (0 at the start)."""
    idx = np.where(np.isfinite(x), np.arange(len(x)), -1)
    idx = np.maximum.accumulate(idx) if len(x) else idx
    return np.where(idx >= 0, x[np.maximum(idx, 0)], 0.0)


def quasi_static_roll(result: Any, vehicle: VehicleParams) -> np.ndarray:
    """Roll [rad] ``m_s h_s acc_y / K_phi``: the steady roll for the measured specific force."""
    moment = vehicle.sprung_mass * vehicle.roll_moment_arm
    return moment * np.asarray(result.imu["acc_y"], dtype=float) / vehicle.roll_stiffness


def open_loop_roll(result: Any, vehicle: VehicleParams, min_speed: float = 3.0) -> np.ndarray:
    """Roll [rad] of the linear model driven by measured steering and speed only."""
    t = np.asarray(result.imu["t"], dtype=float)
    delta = _held(result.steering["t"], result.steering["angle"], t)
    speed = _held(result.speed_sensor["t"], result.speed_sensor["speed"], t)
    cache = DiscreteModelCache(lambda v: (*continuous_matrices(vehicle, v), np.zeros((4, 4))),
                               min_speed=min_speed)
    x = np.zeros(4)
    out = np.zeros(len(t))
    for i in range(1, len(t)):
        if speed[i] >= min_speed:
            model = cache.get(speed[i], t[i] - t[i - 1])
            x = model.F @ x + model.G * delta[i]
        else:
            x = np.zeros(4)
        out[i] = x[PHI]
    return out
