"""The filter keeps following the IMU while the steering is missing (stale or rejected).

Without the road-wheel angle the 3-DOF model has no input, and a filter stopped for the
outage re-enters from straight ahead, in the middle of whatever manoeuvre the truck is in
(a steering sensor rejected for 2 s in a fishhook left the roll estimate wrong for the rest of
the run). Instead, while the steering is older than ``input_timeout`` and the speed and the IMU
are fresh, the 3-DOF filter goes on with the last accepted angle held and treats its error as
unknown: a road-wheel angle error ``e`` acts on the model exactly as the tyre-force
disturbances ``d_F = 2 K_f e``, ``d_M = 2 l_f K_f e`` do (the steering column of the
mass-matrix form, ``F = [2 K_f, 2 l_f K_f, 0, 0]``), so the error is a random walk along that
direction of the disturbance states, of spectral density ``max_steering_rate**2 *
input_timeout`` [rad²/s] (within one ``input_timeout`` it spreads by as much as the fastest
plausible steering moves). The IMU then pins the disturbances, i.e. the steering the truck
actually has. The estimate stays inactive (not published) meanwhile: the prediction needs
the steering. When a steering sample is accepted again, the disturbances give back what the
model now explains, ``(delta_new - delta_held)`` along the same direction, and the filter goes
on from the state it kept (:mod:`roll_predictor.pipeline`).
"""

from __future__ import annotations

import numpy as np

from .estimator import DIST_F, DIST_M, RollEstimator
from .vehicle import VehicleParams


class SteeringCoast:
    """The held steering ``delta`` [rad] of an outage and its error in ``estimator``."""

    def __init__(self, vehicle: VehicleParams, estimator: RollEstimator, delta: float) -> None:
        self.delta = float(delta)
        self.estimator = estimator
        k = 2.0 * vehicle.front_cornering_stiffness
        #: State direction of a road-wheel angle error of 1 rad (N and N m per rad).
        self.direction = np.zeros(estimator.n)
        self.direction[DIST_F], self.direction[DIST_M] = k, k * vehicle.cg_to_front_axle

    def widen(self, dt: float, psd: float) -> None:
        """Add the steering error's random walk of ``psd`` [rad²/s] over ``dt`` [s]."""
        d = self.direction
        self.estimator.P += (psd * dt) * np.outer(d, d)

    def end(self, delta: float) -> None:
        """End the outage: the steering is back at ``delta`` [rad], out of the disturbances."""
        self.estimator.x -= self.direction * (float(delta) - self.delta)
