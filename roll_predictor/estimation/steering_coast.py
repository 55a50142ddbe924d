"""The filter keeps following the IMU while the steering is unknown (rejected or stale).

An outage starts when a steering sample is dropped for its value (out of range, or a step
faster than ``plausibility.max_steering_rate``) or when the steering gets older than
``input_timeout``, and ends with the next accepted sample. Meanwhile the 3-DOF filter goes on
with the last accepted angle held and treats its error as unknown: a road-wheel angle error
``e`` acts on the model exactly as the tyre-force disturbances ``d_F = 2 K_f e``,
``d_M = 2 l_f K_f e`` do (the steering column of the mass-matrix form,
``F = [2 K_f, 2 l_f K_f, 0, 0]``), so the error is a random walk along that direction of the
disturbance states, of spectral density ``max_steering_rate**2 * input_timeout`` [rad²/s]
(within one ``input_timeout`` it spreads as far as the fastest plausible steering moves). The
IMU then pins the disturbances to the steering the truck actually has. When a sample is
accepted again, the disturbances give back what the model now explains,
``(delta_new - delta_held)`` along the same direction: the estimate goes on from where the
truck is, with no jump of the state and no innovations for the gate to reject, whether the
new angle is the truck's (the end of an outage, a dropout) or a faulty sensor's (the truck did
not follow the jump, and the disturbances say so at once). Once the steering is stale the
estimate is inactive (not published: the prediction needs the steering), the filter not
(:mod:`roll_predictor.pipeline`); a filter stopped anyway (speed stale too, or the kinematic
low-speed filter running) re-enters from straight ahead.
"""

from __future__ import annotations

import numpy as np

from ..model.vehicle import VehicleParams
from .estimator import DIST_F, DIST_M, RollEstimator


class SteeringCoast:
    """An outage: held steering ``delta`` [rad], accepted at ``since`` [s], in ``estimator``."""

    def __init__(self, vehicle: VehicleParams, estimator: RollEstimator, delta: float,
                 since: float) -> None:
        self.delta = float(delta)
        self.since = float(since)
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
