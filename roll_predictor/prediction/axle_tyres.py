"""Effective axle tyre characteristics learned from the filter's tyre-force disturbances.

The filter (:mod:`roll_predictor.estimator`) carries what the linear tyres get wrong as a
lateral force ``d_F`` [N] and a yaw moment ``d_M`` [N m]. Split over the axles (the only split
that reproduces both, with ``L = l_f + l_r``)::

    dF_f = (d_M + l_r d_F) / L,        dF_r = (l_f d_F - d_M) / L

each axle's force *now* is ``F = -2 K alpha + dF`` at its slip angle ``alpha`` [rad]
(MODEL.md: ``alpha_f = beta + l_f r / V - delta - eps_f phi``, ``alpha_r = beta - l_r r / V -
eps_r phi``; two tyres of stiffness ``K`` per axle). Along a prediction horizon the slip moves,
so the deficit must move with it: an axle is a pair of brush (Fiala) tyres of small-slip
stiffness ``K`` each at the static load and grip ``C`` [N] together (the most lateral force
the axle can carry), whose loads ``(1 +- l) F_z0`` follow the load transfer ratio ``l`` and whose
stiffness is load-degressive, ``K_i = K x_i (1 - k2 (x_i - 1))``, ``x_i = z (1 +- l)``
(``k2 = load_degression``; ``z`` the axle's load over its static one, from the longitudinal
transfer ``m a_x h_cg / L`` of ``a_x = -r v_y = -r beta V``, the body-axis acceleration of a
side-slipping truck at held speed, which unloads the front axle in a turn)::

    q_i = 2 K (1 - k2 (x_i - 1)) |alpha| / (3 C),
    F = -sign(alpha) C / 2 sum_i x_i (1 - (1 - min(q_i, 1))^3),   (C at the static load)

times a scale ``s`` [-], plus an offset ``c`` [N]. At ``l = 0`` this is one brush of stiffness
``2 K`` and grip ``C``; as the load moves outwards the inner tyre saturates first and the pair
loses stiffness, which is what limits a truck's held-steer load transfer well before ``mu g``.

``C`` is learned from the force now: the maximum a posteriori grip under a log-normal prior
around the configured ``mu`` times the axle's static load (spread ``mu_spread``) and a
Gaussian force measurement. Its variance is the filter's variance of the measured force minus
the characteristic's at the estimated slip: the two share the slip's error, so where the
characteristic is as steep as the linear tyres (small slip) the difference is the disturbance
share alone, which the filter knows poorly even when it knows the force well (a side slip
error and a disturbance that cancels it look alike in a steady turn); where the slip is too
small to tell saturation apart, or too uncertain, the prior wins. ``s`` then takes up what the
brush curve still misses at the current slip (a stiffer or softer tyre than configured), with
the same variance as regulariser, and ``c`` the force it still misses there, so that the
characteristic passes through the force the filter measures now. An offset is what an error
of the estimated slip leaves in the linear range: the horizon's slips carry the same error, so
its forces stay right without the characteristic's slope, which sets the horizon's yaw
stability, being bent to fit one point. A steady turn therefore stays a
steady turn along the horizon, and a growing slip saturates where this truck's tyres do.
Units SI; forces > 0 to the left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..estimation.estimator import DIST_F, DIST_M
from ..model.vehicle import GRAVITY, VehicleParams

#: Grid of the grip search: log of C / C_prior (grip 0.3 to 1.3 times the prior). Capped
#: above: while a transient builds slip faster than the filter's disturbances follow, the
#: force now looks unsaturated and would otherwise be read as more grip than the road has.
_LOG_GRID = np.linspace(math.log(0.3), math.log(1.3), 41)
_GRID = np.exp(_LOG_GRID)
#: Range of the residual scale.
SCALE_RANGE = (0.5, 2.0)
#: Slip step [rad] of the characteristic's slope (central difference).
_SLOPE_STEP = 1e-4


def pair_force(alpha: float, stiffness: float, grip: float, ltr: float, k2: float,
               load: float = 1.0) -> float:
    """Lateral force [N] of an axle (module docstring) at slip ``alpha`` [rad].

    ``stiffness`` [N/rad]: the axle's small-slip stiffness ``2 K`` at the static load;
    ``grip`` [N] at the static load; ``ltr``: the axle's load transfer ratio; ``k2``: load
    degression; ``load``: the axle's load over its static load (longitudinal transfer).
    """
    return float(_pair_grid(alpha, stiffness, np.array([grip]), ltr, k2, load)[0])


def _pair_grid(alpha, stiffness, grips: np.ndarray, ltr: float, k2: float, load=1.0
               ) -> np.ndarray:
    """Return the forces of :func:`pair_force` at every grip of ``grips`` (broadcast)."""
    share = min(abs(ltr), 1.0)
    base = stiffness * np.abs(alpha) / (3.0 * grips)
    total = 0.0
    for x in (load * (1.0 + share), load * (1.0 - share)):
        free = 1.0 - np.minimum(base * np.maximum(1.0 - k2 * (x - 1.0), 0.0), 1.0)
        total = total + x * (1.0 - free * free * free)
    return -np.sign(alpha) * 0.5 * grips * total


@dataclass(frozen=True)
class Axle:
    """An axle's characteristic ``F = scale * pair_force(alpha; stiffness, grip) + offset``."""

    stiffness: float
    grip: float
    scale: float
    offset: float


def learn_axles(alpha: np.ndarray, force: np.ndarray, force_var: np.ndarray,
                stiffness: np.ndarray, prior_grip: np.ndarray, spread: float, ltr: float,
                k2: float, load: np.ndarray) -> list[Axle]:
    """Axle characteristics through the measured ``force`` [N] at slip ``alpha`` [rad].

    One row per axle in every (m, 1) array: ``force_var`` [N²] the variance of the measured
    force; ``stiffness`` [N/rad] the configured small-slip stiffness of the axle;
    ``prior_grip`` [N] the prior on the grip, ``spread`` its log standard deviation; ``ltr``
    the current load transfer ratio and ``k2`` the load degression, ``load`` the axle's
    relative load (see the module docstring).
    """
    var = np.maximum(force_var, 1.0)
    grips = prior_grip * _GRID
    model_forces = _pair_grid(alpha, stiffness, grips, ltr, k2, load)
    cost = (model_forces - force) ** 2 / var + (_LOG_GRID / spread) ** 2
    axles = []
    for i, best in enumerate(np.argmin(cost, axis=1).tolist()):
        model, measured, v = float(model_forces[i, best]), float(force[i, 0]), float(var[i, 0])
        scale = min(max(1.0 + (measured - model) * model / (model * model + v),
                        SCALE_RANGE[0]), SCALE_RANGE[1])
        axles.append(Axle(float(stiffness[i, 0]), float(grips[i, best]), scale,
                          measured - scale * model))
    return axles


class AxleSplit:
    """Axle geometry of one vehicle: slips, linear forces and the disturbance split."""

    def __init__(self, vehicle: VehicleParams, mu: float, spread: float, k2: float) -> None:
        """Axle geometry of ``vehicle`` with the grip prior and the load degression.

        ``mu``: configured friction; ``spread``: log standard deviation of the grip prior;
        ``k2``: load degression of the tyres' stiffness.
        """
        v = vehicle
        self.lf, self.lr = v.cg_to_front_axle, v.cg_to_rear_axle
        self.wheelbase = self.lf + self.lr
        self.kf, self.kr = 2.0 * v.front_cornering_stiffness, 2.0 * v.rear_cornering_stiffness
        self.ef, self.er = v.front_roll_steer, v.rear_roll_steer
        load = v.mass * GRAVITY / self.wheelbase
        self.grip_f, self.grip_r = mu * load * self.lr, mu * load * self.lf
        self.spread = spread
        self.k2 = k2
        # a_x [m/s²] -> relative load change of the front and rear axle (rear: +)
        h_cg = v.sprung_mass * (v.roll_center_height + v.roll_moment_arm) / v.mass
        self.pitch_f = h_cg / (GRAVITY * self.lr)
        self.pitch_r = h_cg / (GRAVITY * self.lf)
        # d_F, d_M -> front, rear axle force rows
        self.split = np.array([[self.lr, 1.0], [self.lf, -1.0]]) / self.wheelbase
        self._stiffness = np.array([[self.kf], [self.kr]])
        self._prior = np.array([[self.grip_f], [self.grip_r]])

    def slips(self, beta: float, r: float, phi: float, speed: float, delta: float
              ) -> tuple[float, float]:
        """Front and rear slip angles [rad]."""
        return (beta + self.lf * r / speed - delta - self.ef * phi,
                beta - self.lr * r / speed - self.er * phi)

    def learn(self, x: np.ndarray, p: np.ndarray, speed: float, delta: float, ltr: float
              ) -> tuple[Axle, Axle]:
        """Front and rear characteristics from the estimate ``x`` (6,) and covariance ``p``.

        ``ltr``: the current load transfer ratio (both axles carry it, as with a roll
        stiffness split in proportion to the static axle loads).
        """
        a_f, a_r = self.slips(x[0], x[1], x[3], speed, delta)
        alpha = np.array([[a_f], [a_r]])
        a_x = -x[1] * x[0] * speed
        load = np.array([[1.0 - self.pitch_f * a_x], [1.0 + self.pitch_r * a_x]])
        d_f, d_r = self.split @ x[DIST_F:DIST_M + 1]
        var = self._residual_variance(p, speed, alpha, ltr, load)
        front, rear = learn_axles(
            alpha, np.array([[-self.kf * a_f + d_f], [-self.kr * a_r + d_r]]),
            var, self._stiffness, self._prior, self.spread, ltr, self.k2, load)
        return front, rear

    def _residual_variance(self, p: np.ndarray, speed: float, alpha: np.ndarray, ltr: float,
                           load: np.ndarray) -> np.ndarray:
        """(2, 1) variance [N²] of each axle's measured force minus its characteristic's.

        The measured force ``-2 K alpha + dF`` and the characteristic at the estimated slip
        ``alpha`` share the slip's error: where the characteristic is as steep as the linear
        tyres (small slip), the difference is the disturbance share ``dF`` alone, which the
        filter knows poorly even when it knows the sum well (a side slip error and a
        disturbance that cancels it look the same in a steady turn). Gradients over
        ``[beta, r, phi_dot, phi, d_F, d_M]``; the characteristic's slope is the prior's.
        """
        slip_rows = np.array([[1.0, self.lf / speed, 0.0, -self.ef, 0.0, 0.0],
                              [1.0, -self.lr / speed, 0.0, -self.er, 0.0, 0.0]])
        h = _SLOPE_STEP
        slope = (_pair_grid(alpha + h, self._stiffness, self._prior, ltr, self.k2, load)
                 - _pair_grid(alpha - h, self._stiffness, self._prior, ltr, self.k2, load)
                 ) / (2.0 * h)
        rows = -(self._stiffness + slope) * slip_rows
        rows[:, DIST_F:DIST_M + 1] = self.split
        return ((rows @ p[:6, :6]) * rows).sum(axis=1, keepdims=True)
