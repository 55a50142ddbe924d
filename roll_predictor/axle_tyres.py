"""Effective axle tyre characteristics learned from the filter's tyre-force disturbances.

The filter (:mod:`roll_predictor.estimator`) carries what the linear tyres get wrong as a
lateral force ``d_F`` [N] and a yaw moment ``d_M`` [N m]. Split over the axles (the only split
that reproduces both, with ``L = l_f + l_r``)::

    dF_f = (d_M + l_r d_F) / L,        dF_r = (l_f d_F - d_M) / L

each axle's force *now* is ``F = -2 K alpha + dF`` at its slip angle ``alpha`` [rad]
(MODEL.md: ``alpha_f = beta + l_f r / V - delta - eps_f phi``, ``alpha_r = beta - l_r r / V -
eps_r phi``; two tyres of stiffness ``K`` per axle). Along a prediction horizon the slip moves,
so the deficit must move with it: an axle is described by a brush (Fiala) characteristic of
small-slip stiffness ``2 K`` and grip ``C`` [N] (the most lateral force it can carry),

    q = 2 K |alpha| / (3 C),  F = -2 K alpha (1 - q + q^2 / 3)   (q < 1),  -C sign(alpha) else,

times a scale ``s`` [-]. ``C`` is learned from the force now: the maximum a posteriori grip
under a log-normal prior around the configured ``mu`` times the axle's static load (spread
``mu_spread``) and a Gaussian force measurement of the filter's own variance of that force
(slip and disturbance together: the filter knows their sum far better than either); where
the slip is too small to tell saturation apart, the prior wins. ``s`` then takes up what the
brush curve still misses at the current slip (a stiffer or softer tyre than configured), with
the same measurement variance as regulariser, so that the characteristic passes through the
force the filter measures now (to within its uncertainty). A steady turn therefore stays a
steady turn along the horizon, and a growing slip saturates where this truck's tyres do.
Units SI; forces > 0 to the left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .estimator import DIST_F, DIST_M
from .vehicle import GRAVITY, VehicleParams

#: Grid of the grip search: log of C / C_prior (grip 0.3 to 2 times the prior).
_LOG_GRID = np.linspace(math.log(0.3), math.log(2.0), 41)
#: Range of the residual scale.
SCALE_RANGE = (0.5, 2.0)


def brush_axle(alpha: float, stiffness: float, grip: float) -> float:
    """Lateral force [N] of an axle: brush curve, small-slip ``stiffness`` [N/rad], ``grip`` [N]."""
    linear = stiffness * alpha
    q = abs(linear) / (3.0 * grip)
    if q >= 1.0:
        return -grip if alpha > 0.0 else grip
    return -linear * (1.0 - q + q * q / 3.0)


def _brush_grid(alpha: float, stiffness: float, grips: np.ndarray) -> np.ndarray:
    linear = stiffness * alpha
    q = np.minimum(abs(linear) / (3.0 * grips), 1.0)
    return -np.sign(alpha) * grips * (1.0 - (1.0 - q) ** 3)


@dataclass(frozen=True)
class Axle:
    """An axle's effective characteristic ``F(alpha) = scale * brush(alpha; stiffness, grip)``."""

    stiffness: float
    grip: float
    scale: float

    def force(self, alpha: float) -> float:
        """Lateral force [N] at slip angle ``alpha`` [rad]."""
        return self.scale * brush_axle(alpha, self.stiffness, self.grip)


def learn_axle(alpha: float, force: float, force_var: float, stiffness: float,
               prior_grip: float, spread: float) -> Axle:
    """Axle characteristic through the measured ``force`` [N] at slip ``alpha`` [rad].

    ``force_var`` [N²]: variance of the measured force; ``prior_grip`` [N] and ``spread``
    (log standard deviation) the prior on the grip; ``stiffness`` [N/rad] the configured
    small-slip stiffness of the axle (see the module docstring).
    """
    var = max(force_var, 1.0)
    grips = prior_grip * np.exp(_LOG_GRID)
    cost = (_brush_grid(alpha, stiffness, grips) - force) ** 2 / var + (_LOG_GRID / spread) ** 2
    grip = float(grips[int(np.argmin(cost))])
    model = brush_axle(alpha, stiffness, grip)
    scale = 1.0 + (force - model) * model / (model * model + var)
    return Axle(stiffness, grip, min(max(scale, SCALE_RANGE[0]), SCALE_RANGE[1]))


class AxleSplit:
    """Axle geometry of one vehicle: slips, linear forces and the disturbance split."""

    def __init__(self, vehicle: VehicleParams, mu: float, spread: float) -> None:
        """``mu``: configured friction; ``spread``: log standard deviation of the grip prior."""
        v = vehicle
        self.lf, self.lr = v.cg_to_front_axle, v.cg_to_rear_axle
        self.wheelbase = self.lf + self.lr
        self.kf, self.kr = 2.0 * v.front_cornering_stiffness, 2.0 * v.rear_cornering_stiffness
        self.ef, self.er = v.front_roll_steer, v.rear_roll_steer
        load = v.mass * GRAVITY / self.wheelbase
        self.grip_f, self.grip_r = mu * load * self.lr, mu * load * self.lf
        self.spread = spread
        # d_F, d_M -> front, rear axle force rows
        self.split = np.array([[self.lr, 1.0], [self.lf, -1.0]]) / self.wheelbase

    def slips(self, beta: float, r: float, phi: float, speed: float, delta: float
              ) -> tuple[float, float]:
        """Front and rear slip angles [rad]."""
        return (beta + self.lf * r / speed - delta - self.ef * phi,
                beta - self.lr * r / speed - self.er * phi)

    def learn(self, x: np.ndarray, p: np.ndarray, speed: float, delta: float
              ) -> tuple[Axle, Axle]:
        """Front and rear characteristics from the estimate ``x`` (6,) and covariance ``p``."""
        a_f, a_r = self.slips(x[0], x[1], x[3], speed, delta)
        d_f, d_r = self.split @ x[DIST_F:DIST_M + 1]
        # the measured axle force -2 K alpha + dF: gradients over [beta, r, phi_dot, phi, d]
        rows = np.zeros((2, 6))
        rows[0, :4] = -self.kf * np.array([1.0, self.lf / speed, 0.0, -self.ef])
        rows[1, :4] = -self.kr * np.array([1.0, -self.lr / speed, 0.0, -self.er])
        rows[:, DIST_F:DIST_M + 1] = self.split
        var_f, var_r = np.einsum("ij,jk,ik->i", rows, p[:6, :6], rows)
        return (learn_axle(a_f, -self.kf * a_f + d_f, var_f, self.kf, self.grip_f, self.spread),
                learn_axle(a_r, -self.kr * a_r + d_r, var_r, self.kr, self.grip_r, self.spread))

    def disturbances(self, f_f: float, f_r: float, a_f: float, a_r: float
                     ) -> tuple[float, float]:
        """``(d_F, d_M)`` of axle forces ``f_f``, ``f_r`` [N] at slips ``a_f``, ``a_r`` [rad]."""
        df = f_f + self.kf * a_f
        dr = f_r + self.kr * a_r
        return df + dr, self.lf * df - self.lr * dr
