"""What the horizon must keep from the truck's recent past: model residual and axle grip.

Two slowly varying quantities, learned on message time from the filter's estimates at each new
horizon (:meth:`HorizonAnchor.update`) and carried along it (:mod:`roll_predictor.prediction`,
``friction = 'anchored'``):

Model residual ``w`` (4,) [rad/s, rad/s², rad/s², rad/s]
    the rate at which the filter's estimate of the model states ``[beta, r, phi_dot, phi]``
    moves that the horizon's model does not explain:
    ``w = (x_k - x_k-1) / dt - (f(x_k-1) + f(x_k)) / 2`` with ``f(x) = A x + B delta`` the
    horizon's continuous model (tyre-force disturbances held). A model that is not the truck
    is corrected by every filter update by the same amount on average (the real roll and yaw
    balance, road bank, the disturbances relaxing between updates); held along the horizon,
    ``w`` makes the current state of a steady turn a fixed point of the prediction and keeps
    the truck's persistent mismatch in it. That mismatch is a function of the turn (a roll
    moment arm, roll or tyre characteristic that is not the truck's misses a rate that grows
    with the turn and changes sign with it), not a constant disturbance: the residual belongs
    to the turn it was learned in. When the truck turns the other way (its lateral specific
    force ``a_y + g phi`` of the horizon's model changes sign beyond
    :data:`RESIDUAL_FORCE_FLOOR`), the residual of the previous turn is forgotten and learned
    anew; along the horizon it is carried only as far as the horizon turns the same way
    (:mod:`roll_predictor.prediction`).
Axle characteristics
    each axle's grip, residual scale and force offset (:mod:`roll_predictor.axle_tyres`)
    learned from the filter's tyre forces at every update, as ``log(grip)``, ``scale`` and
    ``offset``.

Both are first-order low passes of time constant ``time_constant`` [s], so the sensor noise
that moves the filter's disturbances from one step to the next does not move the horizon's
tyres; the first update after a reset, or after a gap longer than the time constant, takes the
learned values as they are and restarts the residual from zero.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.vehicle import GRAVITY
from ..model.yaw_roll import PHI, ay_row
from .axle_tyres import Axle, AxleSplit

#: Number of model states the residual covers.
N_MODEL = 4
#: ``E0`` [m/s²]: lateral specific force ``a_y + g phi`` below which the truck counts as
#: driving straight for the model residual (a road bank or a gentle curve: the residual is
#: then held whatever the horizon does); above it, the residual belongs to the turn's side.
RESIDUAL_FORCE_FLOOR = 0.5


def specific_force(a: np.ndarray, b: np.ndarray, x: np.ndarray, speed: float, delta: float
                   ) -> float:
    """Lateral specific force ``a_y + g phi`` [m/s²] of the model ``a`` (n x n), ``b`` at ``x``."""
    row, feed = ay_row(a, b, speed)
    return float(row @ x + feed * delta + GRAVITY * x[PHI])


class HorizonAnchor:
    """Low-passed model residual and axle characteristics (see the module docstring)."""

    def __init__(self, axles: AxleSplit, time_constant: float) -> None:
        """``axles``: the vehicle's axle geometry and prior; ``time_constant`` [s] > 0."""
        if not time_constant > 0.0:
            raise ValueError(f"prediction.residual_time_constant = {time_constant} s must "
                             f"be > 0")
        self.axles = axles
        self.time_constant = float(time_constant)
        self.reset()

    def reset(self) -> None:
        """Forget the past (the filter re-initialised)."""
        self.residual = np.zeros(N_MODEL)
        self._side = 0.0  # sign of the turn the residual was learned in (0: straight)
        self._last: tuple[float, np.ndarray, np.ndarray] | None = None  # t, x, f(x)
        self._params: np.ndarray | None = None  # log grip, scale, offset (front, rear)

    def update(self, t: float, x: np.ndarray, p: np.ndarray, speed: float, delta: float,
               a: np.ndarray, b: np.ndarray, ltr: float) -> None:
        """Learn from the estimate ``x`` (6,), ``p`` (6x6) at ``t`` [s].

        ``a`` (6x6), ``b`` (6,): the horizon's continuous model at ``speed`` [m/s];
        ``delta`` [rad] the steer; ``ltr`` the current load transfer ratio.
        """
        f = a[:N_MODEL] @ x + b[:N_MODEL] * delta
        front, rear = self.axles.learn(x, p, speed, delta, ltr)
        params = np.array([math.log(front.grip), front.scale, front.offset,
                           math.log(rear.grip), rear.scale, rear.offset])
        last = self._last
        self._last = (t, x[:N_MODEL].copy(), f)
        if last is None or not 0.0 < t - last[0] <= self.time_constant:
            # first update, repeated stamp, or a gap (no prediction for a while): no rate
            if last is not None and t - last[0] > self.time_constant:
                self.residual, self._params = np.zeros(N_MODEL), params
            self._params = params if self._params is None else self._params
            return
        self._follow_turn(specific_force(a, b, x, speed, delta))
        dt = t - last[0]
        gain = min(dt / self.time_constant, 1.0)
        rate = (x[:N_MODEL] - last[1]) / dt - 0.5 * (f + last[2])
        self.residual += gain * (rate - self.residual)
        self._params = params if self._params is None else (
            self._params + gain * (params - self._params))

    def _follow_turn(self, force: float) -> None:
        """Forget the residual when the turn (``force`` = ``a_y + g phi`` [m/s²]) changes side."""
        if abs(force) <= RESIDUAL_FORCE_FLOOR:
            return
        side = math.copysign(1.0, force)
        if side != self._side:
            if self._side:
                self.residual = np.zeros(N_MODEL)
            self._side = side

    def characteristics(self) -> tuple[Axle, Axle] | None:
        """Front and rear axle characteristics learned so far (None before any update)."""
        if self._params is None:
            return None
        lg_f, s_f, c_f, lg_r, s_r, c_r = (float(v) for v in self._params)
        ax = self.axles
        return Axle(ax.kf, math.exp(lg_f), s_f, c_f), Axle(ax.kr, math.exp(lg_r), s_r, c_r)
