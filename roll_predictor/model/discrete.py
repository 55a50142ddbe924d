"""Exact zero-order-hold discretisation with Van Loan process noise, cached per (speed, dt).

For ``x' = A x + B u + w`` with white ``w`` of spectral density ``Qc`` and ``u`` held over the
step ``dt`` [s]:

    F = expm(A dt),  G = (int_0^dt expm(A s) ds) B,  Q = int_0^dt expm(A s) Qc expm(A s)^T ds

computed exactly with one matrix exponential each (Van Loan 1978). The 3-DOF model depends on
speed, so the discrete model is cached by speed bin and step: a repeated (speed, dt) pair costs
no new exponential. Each bin is evaluated at its centre, so the model returned for a key never
depends on which sample filled the cache first.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.linalg import expm

#: Continuous model at one speed: ``speed -> (A (n x n), B (n,), Qc (n x n))``.
ContinuousModel = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


class LowSpeedError(ValueError):
    """The speed is below the minimum where the 1/V model is valid."""


@dataclass(frozen=True)
class DiscreteModel:
    """Discrete model ``x_k+1 = F x_k + G u_k + w_k``, ``cov(w_k) = Q``, at ``speed`` and ``dt``.

    ``A`` and ``B`` are the continuous matrices it was made from (for output rows).
    """

    F: np.ndarray
    G: np.ndarray
    Q: np.ndarray
    A: np.ndarray
    B: np.ndarray
    speed: float
    dt: float


def zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold ``(F, G)`` of ``x' = A x + B u`` over ``dt`` [s].

    ``a`` (..., n, n) and ``b`` (..., n) may be stacks of models: one batched matrix
    exponential then discretises them all (much faster than one call each for small ``n``).
    """
    n = a.shape[-1]
    block = np.zeros(a.shape[:-2] + (n + 1, n + 1))
    block[..., :n, :n] = a
    block[..., :n, n] = b
    e = expm(block * dt)
    return e[..., :n, :n], e[..., :n, n]


def van_loan(a: np.ndarray, qc: np.ndarray, dt: float) -> np.ndarray:
    """Return the discrete covariance of white noise of spectral density ``qc`` over ``dt``."""
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = qc
    block[n:, n:] = a.T
    e = expm(block * dt)
    phi = e[n:, n:].T
    q = phi @ e[:n, n:]
    return 0.5 * (q + q.T)


def discretize(a: np.ndarray, b: np.ndarray, qc: np.ndarray, dt: float, speed: float = math.nan
               ) -> DiscreteModel:
    """ZOH + Van Loan discretisation of one continuous model over ``dt`` [s]."""
    f, g = zoh(a, b, dt)
    # contiguous copies: the compiled filter (roll_predictor.kernels) takes them as they are
    return DiscreteModel(F=np.ascontiguousarray(f), G=np.ascontiguousarray(g),
                         Q=van_loan(a, qc, dt), A=a, B=b, speed=speed, dt=dt)


class DiscreteModelCache:
    """Discrete models of a speed-dependent continuous model, cached by (speed bin, dt).

    Args:
        continuous: ``speed -> (A, B, Qc)``.
        min_speed: below this speed [m/s] the 1/V model is not valid; :meth:`get` raises
            :class:`LowSpeedError`.
        speed_resolution: speed bin width [m/s]; the model is evaluated at the bin centre.
        dt_resolution: steps closer than this [s] share an entry.
        max_entries: least-recently-used entries beyond this are dropped (bounded memory).
    """

    def __init__(self, continuous: ContinuousModel, min_speed: float = 3.0,
                 speed_resolution: float = 0.05, dt_resolution: float = 1e-5,
                 max_entries: int = 4096) -> None:
        for name, value in (("min_speed", min_speed), ("speed_resolution", speed_resolution),
                            ("dt_resolution", dt_resolution)):
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name} = {value} must be finite and > 0")
        if max_entries < 1:
            raise ValueError(f"max_entries = {max_entries} must be >= 1")
        self._continuous = continuous
        self.min_speed = float(min_speed)
        self.speed_resolution = float(speed_resolution)
        self.dt_resolution = float(dt_resolution)
        self.max_entries = int(max_entries)
        self._cache: OrderedDict[tuple[int, int], DiscreteModel] = OrderedDict()
        self.misses = 0

    def __len__(self) -> int:
        """Return the number of cached entries."""
        return len(self._cache)

    def get(self, speed: float, dt: float) -> DiscreteModel:
        """Discrete model for forward ``speed`` [m/s] and step ``dt`` [s] (> 0)."""
        if not math.isfinite(speed) or speed < self.min_speed:
            raise LowSpeedError(f"speed {speed} m/s is below the model's minimum "
                                f"{self.min_speed} m/s")
        if not math.isfinite(dt) or dt <= 0.0:
            raise ValueError(f"dt = {dt} s must be finite and > 0")
        key = (int(speed / self.speed_resolution), max(1, round(dt / self.dt_resolution)))
        model = self._cache.get(key)
        if model is not None:
            self._cache.move_to_end(key)
            return model
        self.misses += 1
        centre = (key[0] + 0.5) * self.speed_resolution
        step = key[1] * self.dt_resolution
        a, b, qc = self._continuous(centre)
        model = discretize(a, b, qc, step, speed=centre)
        self._cache[key] = model
        if len(self._cache) > self.max_entries:
            self._cache.popitem(last=False)
        return model

    def clear(self) -> None:
        """Drop every cached entry (after a parameter change)."""
        self._cache.clear()
