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

from ..kernels import axles
from ..model.vehicle import GRAVITY, VehicleParams

#: Grid of the grip search: log of C / C_prior (grip 0.3 to 1.3 times the prior). Capped
#: above: while a transient builds slip faster than the filter's disturbances follow, the
#: force now looks unsaturated and would otherwise be read as more grip than the road has.
_LOG_GRID = np.linspace(math.log(0.3), math.log(1.3), 41)
_GRID = np.exp(_LOG_GRID)
#: Range of the residual scale.
SCALE_RANGE = (0.5, 2.0)
_SCALE_RANGE = np.array(SCALE_RANGE)
#: Slip step [rad] of the characteristic's slope (central difference).
_SLOPE_STEP = 1e-4


def pair_force(alpha: float, stiffness: float, grip: float, ltr: float, k2: float,
               load: float = 1.0) -> float:
    """Lateral force [N] of an axle (module docstring) at slip ``alpha`` [rad].

    ``stiffness`` [N/rad]: the axle's small-slip stiffness ``2 K`` at the static load;
    ``grip`` [N] at the static load; ``ltr``: the axle's load transfer ratio; ``k2``: load
    degression; ``load``: the axle's load over its static load (longitudinal transfer).
    """
    return float(axles.pair_force(float(alpha), float(stiffness), float(grip), float(ltr),
                                  float(k2), float(load)))


@dataclass(frozen=True)
class Axle:
    """An axle's characteristic ``F = scale * pair_force(alpha; stiffness, grip) + offset``."""

    stiffness: float
    grip: float
    scale: float
    offset: float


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
        self._geometry = np.concatenate([self.split.ravel(), [
            self.lf, self.lr, self.kf, self.kr, self.ef, self.er, self.pitch_f, self.pitch_r,
            self.grip_f, self.grip_r, self.k2]])

    def slips(self, beta: float, r: float, phi: float, speed: float, delta: float
              ) -> tuple[float, float]:
        """Front and rear slip angles [rad]."""
        return (beta + self.lf * r / speed - delta - self.ef * phi,
                beta - self.lr * r / speed - self.er * phi)

    def learn(self, x: np.ndarray, p: np.ndarray, speed: float, delta: float, ltr: float
              ) -> tuple[Axle, Axle]:
        """Front and rear characteristics from the estimate ``x`` (6,) and covariance ``p``.

        ``ltr``: the current load transfer ratio (both axles carry it, as with a roll
        stiffness split in proportion to the static axle loads). The grip is the maximum a
        posteriori one on a grid (module docstring) under the variance of the measured force
        minus the characteristic's, which share the slip's error: where the characteristic is
        as steep as the linear tyres (small slip), the difference is the disturbance share
        ``dF`` alone, which the filter knows poorly even when it knows the sum well (a side
        slip error and a disturbance that cancels it look the same in a steady turn); the
        characteristic's slope there is the prior's (:func:`roll_predictor.kernels.axles.learn`).
        """
        out = axles.learn(np.ascontiguousarray(x, dtype=float),
                          np.ascontiguousarray(p, dtype=float), float(speed), float(delta),
                          float(ltr), self._geometry, self.spread, _LOG_GRID, _GRID,
                          _SLOPE_STEP, _SCALE_RANGE).tolist()
        return Axle(*out[0]), Axle(*out[1])
