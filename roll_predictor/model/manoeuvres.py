"""Open-loop manoeuvres on the linear 3-DOF model: sine-steer lane change and ZOH simulation.

State ``x = [beta, r, phi_dot, phi]`` and steer ``delta`` [rad] as in :mod:`roll_predictor.model`
(body frame x forward, y left, z up; ``delta > 0`` steers left). The path of the CG is tracked in
the road frame with small angles: heading ``psi' = r`` [rad] and lateral offset
``y' = V (beta + psi)`` [m, > 0 to the left]. Simulation uses the exact zero-order-hold
discretisation :func:`roll_predictor.discrete.zoh`: the steer is held constant over each sample
interval, so there is no integration error beyond that hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .discrete import zoh
from .vehicle import VehicleParams
from .yaw_roll import BETA, R, continuous_matrices

#: Default sample step of the simulations [s].
DEFAULT_DT = 0.005

#: Simulated time after the steer ends, used to let the offset settle [s].
SETTLE_TIME = 20.0


@dataclass(frozen=True)
class SineSteer:
    """One-period sine steer ``delta(t) = amplitude sin(2 pi t / duration)`` on ``[0, duration]``.

    Attributes:
        amplitude: peak road-wheel angle [rad] (> 0 steers left first).
        duration: steer period [s] (the manoeuvre length divided by the speed).
    """

    amplitude: float
    duration: float

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """Steer angle [rad] at times ``t`` [s]; zero before 0 and after ``duration``."""
        t = np.asarray(t, dtype=float)
        inside = (t >= 0.0) & (t <= self.duration)
        return np.where(inside, self.amplitude * np.sin(2.0 * math.pi * t / self.duration), 0.0)


def time_grid(duration: float, dt: float = DEFAULT_DT) -> np.ndarray:
    """Uniform times ``0, dt, ..., duration`` [s] (the last one at or just past ``duration``)."""
    if not math.isfinite(dt) or dt <= 0.0:
        raise ValueError(f"dt = {dt} s must be finite and > 0")
    return np.arange(int(math.ceil(duration / dt - 1e-9)) + 1) * dt


def _uniform_step(t: np.ndarray) -> float:
    """Step of a uniform time grid [s]; ``ValueError`` if ``t`` is not uniform and increasing."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("t must be a 1-D array of at least two times")
    steps = np.diff(t)
    dt = float(steps.mean())
    if dt <= 0.0 or not np.allclose(steps, dt, rtol=1e-6, atol=1e-12):
        raise ValueError("t must be uniformly spaced and increasing")
    return dt


def simulate_lti(a: np.ndarray, b: np.ndarray, dt: float, u: np.ndarray,
                 x0: np.ndarray | None = None) -> np.ndarray:
    """States ``(len(u), n)`` of ``x' = A x + B u`` with ``u[k]`` held over ``[t_k, t_k + dt)``."""
    f, g = zoh(a, b, dt)
    u = np.asarray(u, dtype=float)
    x = np.zeros((u.size, a.shape[0]))
    if x0 is not None:
        x[0] = x0
    for k in range(u.size - 1):
        x[k + 1] = f @ x[k] + g * u[k]
    return x


def simulate_linear(vehicle: VehicleParams, speed: float, t: np.ndarray, delta: np.ndarray,
                    x0: np.ndarray | None = None) -> np.ndarray:
    """States ``(N, 4)`` ``[beta, r, phi_dot, phi]`` of the linear model at ``speed`` [m/s].

    ``t`` [s] must be uniform; ``delta[k]`` [rad] is held from ``t[k]`` to ``t[k+1]``.
    """
    a, b = continuous_matrices(vehicle, speed)
    return simulate_lti(a, b, _uniform_step(t), delta, x0)


def path_matrices(vehicle: VehicleParams, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Return A (6x6), B (6,) of the model plus heading ``psi`` [rad] and offset ``y`` [m]."""
    a, b = continuous_matrices(vehicle, speed)
    a6 = np.zeros((6, 6))
    a6[:4, :4] = a
    a6[4, R] = 1.0  # psi' = r
    a6[5, BETA] = speed  # y' = V (beta + psi)
    a6[5, 4] = speed
    return a6, np.concatenate([b, [0.0, 0.0]])


def simulate_path(vehicle: VehicleParams, speed: float, t: np.ndarray,
                  delta: np.ndarray) -> np.ndarray:
    """States ``(N, 6)`` ``[beta, r, phi_dot, phi, psi, y]`` from rest (:func:`path_matrices`)."""
    a6, b6 = path_matrices(vehicle, speed)
    return simulate_lti(a6, b6, _uniform_step(t), delta)


def unit_sine_offsets(vehicle: VehicleParams, speed: float, length: float = 50.0,
                      dt: float = DEFAULT_DT) -> tuple[float, float]:
    """Lateral CG offsets [m] per radian of a one-period sine steer over ``length`` [m].

    Returns ``(offset at the end of the steer, settled final offset)``; the final heading is
    zero because the steer integrates to zero.
    """
    duration = length / speed
    t = time_grid(duration + SETTLE_TIME, dt)
    y = simulate_path(vehicle, speed, t, SineSteer(1.0, duration)(t))[:, 5]
    return float(np.interp(duration, t, y)), float(y[-1])


def sine_lane_change_steer(vehicle: VehicleParams, speed: float, offset: float = 3.6,
                           length: float = 50.0, dt: float = DEFAULT_DT) -> SineSteer:
    """One-period sine steer over ``length`` [m] that ends ``offset`` [m] to the left.

    The amplitude [rad] follows by linearity: simulate a unit-amplitude steer with the path
    states until the motion has settled and scale to the wanted final lateral offset of the CG.
    """
    _, settled = unit_sine_offsets(vehicle, speed, length, dt)
    return SineSteer(amplitude=offset / settled, duration=length / speed)


def lane_change(vehicle: VehicleParams, speed: float, steer: SineSteer, duration: float = 7.0,
                dt: float = DEFAULT_DT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t [s], delta [rad], states (N, 4))`` of ``vehicle`` driving ``steer`` from rest."""
    t = time_grid(duration, dt)
    delta = steer(t)
    return t, delta, simulate_linear(vehicle, speed, t, delta)


@dataclass(frozen=True)
class LobePeaks:
    """First two opposite-sign peaks of a lane-change response.

    Attributes:
        first: value of the first peak (signed, units of the signal).
        t_first: time of the first peak [s].
        second: value of the opposite-sign peak after it (signed).
        t_second: time of the second peak [s].
        t_cross: interpolated zero crossing between the two peaks [s] (a phase-delay measure).
    """

    first: float
    t_first: float
    second: float
    t_second: float
    t_cross: float


def lobe_peaks(t: np.ndarray, y: np.ndarray, threshold: float = 0.05) -> LobePeaks:
    """First and second peak of ``y(t)``.

    The start is skipped until ``|y|`` exceeds ``threshold`` times its maximum, so tiny
    initial-lag wiggles of the opposite sign are not taken for the first peak.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    start = int(np.argmax(np.abs(y) > threshold * np.abs(y).max()))
    sign = math.copysign(1.0, y[start])
    cross = start + int(np.argmax(sign * y[start:] < 0.0))
    if cross == start:
        raise ValueError("the signal does not change sign: no second peak")
    rest = sign * y[cross:]
    end = cross + (int(np.argmax(rest > 0.0)) if np.any(rest > 0.0) else rest.size)
    i1 = start + int(np.argmax(sign * y[start:cross]))
    i2 = cross + int(np.argmax(-sign * y[cross:end]))
    y0, y1 = y[cross - 1], y[cross]
    t_cross = t[cross - 1] + (t[cross] - t[cross - 1]) * y0 / (y0 - y1)
    return LobePeaks(float(y[i1]), float(t[i1]), float(y[i2]), float(t[i2]), float(t_cross))
