"""Load transfer ratio (LTR) of the 3-DOF yaw-roll model as a linear output.

    LTR = (F_z,right - F_z,left) / (F_z,right + F_z,left)
        = 2 (K_phi phi + C_phi phi_dot + m_s h_R a_y) / (m g T)

from the moment balance of the unsprung body about the ground contact (unsprung mass
neglected; MODEL.md, "Load transfer and time to rollover"). ``T`` is the track width [m],
``h_R`` the roll-centre height above the ground [m] and ``a_y = V (beta' + r)`` the lateral
acceleration on the roll axis [m/s²] (:func:`roll_predictor.model.ay_row`). With the sign
conventions of :mod:`roll_predictor.model` (phi > 0 right side down) the LTR is > 0 in a left
turn, where the right wheels carry more load; ``|LTR| = 1`` is wheel lift.

Because ``a_y`` has a steer feed-through, so does the LTR: ``LTR = row . x + feed delta`` with
``x = [beta, r, phi_dot, phi, ...]`` and ``delta`` the front road-wheel angle [rad]; with an
augmented A (tyre-force disturbance states after the model state) the row covers every state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .vehicle import GRAVITY, VehicleParams
from .yaw_roll import PHI, PHI_DOT, ay_row, continuous_matrices


@dataclass(frozen=True)
class LinearOutput:
    """A scalar output ``y = row . x + feed delta`` of the model at one speed.

    Attributes:
        row: (n,) gain on ``[beta, r, phi_dot, phi, ...]``.
        feed: steer feed-through [per rad of road-wheel angle].
    """

    row: np.ndarray
    feed: float

    def value(self, x: np.ndarray, delta: float) -> float:
        """Output for state ``x`` (its leading ``len(row)`` entries) and steer ``delta`` [rad]."""
        n = len(self.row)
        return float(self.row @ np.asarray(x)[:n] + self.feed * delta)

    def variance(self, cov: np.ndarray) -> float:
        """Output variance for a state covariance ``cov`` (steer taken as exact)."""
        n = len(self.row)
        cov = np.asarray(cov)[:n, :n]
        return float(self.row @ cov @ self.row)

    def value_and_std(self, x: np.ndarray, cov: np.ndarray, delta: float) -> tuple[float, float]:
        """Output value and its standard deviation."""
        return self.value(x, delta), float(np.sqrt(max(self.variance(cov), 0.0)))


def ltr_output(vehicle: VehicleParams, a: np.ndarray, b: np.ndarray, speed: float
               ) -> LinearOutput:
    """LTR as a linear output, from continuous ``A`` (n x n) and ``B`` (n,) at ``speed`` [m/s]."""
    ay, ay_feed = ay_row(np.asarray(a), np.asarray(b), speed)
    scale = 2.0 / (vehicle.mass * GRAVITY * vehicle.track_width)
    lever = vehicle.sprung_mass * vehicle.roll_center_height
    row = lever * ay
    row[PHI] += vehicle.roll_stiffness
    row[PHI_DOT] += vehicle.roll_damping
    return LinearOutput(row=scale * row, feed=scale * lever * ay_feed)


def ltr_output_at(vehicle: VehicleParams, speed: float) -> LinearOutput:
    """LTR as a linear output at forward ``speed`` [m/s] (builds the continuous model)."""
    a, b = continuous_matrices(vehicle, speed)
    return ltr_output(vehicle, a, b, speed)


def roll_output(n: int = 4) -> LinearOutput:
    """Roll angle ``phi`` [rad] as a linear output over ``n`` states (limit without geometry)."""
    row = np.zeros(n)
    row[PHI] = 1.0
    return LinearOutput(row=row, feed=0.0)


def static_ltr(vehicle: VehicleParams, lateral_acceleration: float, roll: float) -> float:
    """Quasi-static LTR of a steady turn from ``a_y`` [m/s²] and roll ``phi`` [rad].

    In a steady turn the roll moment balance is ``K_phi phi = m_s h_s (a_y + g phi)``, so the
    LTR becomes the rigid-body textbook form with the CG lateral shift added::

        LTR = 2 m_s ((h_R + h_s) a_y + g h_s phi) / (m g T)

    Useful as an independent check and for the steady-state rollover threshold.
    """
    ms, hs = vehicle.sprung_mass, vehicle.roll_moment_arm
    moment = (vehicle.roll_center_height + hs) * lateral_acceleration + GRAVITY * hs * roll
    return 2.0 * ms * moment / (vehicle.mass * GRAVITY * vehicle.track_width)
