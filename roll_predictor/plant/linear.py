"""Linear 3-DOF reference (MODEL.md mass-matrix form) used by the scenario drivers.

The plant's drivers need the steady-state curvature gain of the vehicle for feed-forward
steering; this module computes it from MODEL.md's ``M x' = K x + F delta`` so that the plant
package does not depend on the filter's model module.
"""

from __future__ import annotations

import numpy as np

from ..vehicle import GRAVITY, VehicleParams


def linear_matrices(vehicle: VehicleParams, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``A`` (4x4) and ``B`` (4,) of state ``[beta, r, phi_dot, phi]`` at ``speed``."""
    v = vehicle
    m, ms, hs, V = v.mass, v.sprung_mass, v.roll_moment_arm, float(speed)
    kf, kr, lf, lr = (v.front_cornering_stiffness, v.rear_cornering_stiffness,
                      v.cg_to_front_axle, v.cg_to_rear_axle)
    ef, er, ixz = v.front_roll_steer, v.rear_roll_steer, v.roll_yaw_product_of_inertia
    mass = np.array([[m * V, 0.0, -ms * hs, 0.0],
                     [0.0, v.yaw_inertia, -ixz, 0.0],
                     [-ms * hs * V, -ixz, v.roll_inertia, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])
    stiff = np.array([
        [-2 * (kf + kr), -2 * (lf * kf - lr * kr) / V - m * V, 0.0, 2 * (kf * ef + kr * er)],
        [-2 * (lf * kf - lr * kr), -2 * (lf ** 2 * kf + lr ** 2 * kr) / V, 0.0,
         2 * (lf * kf * ef - lr * kr * er)],
        [0.0, ms * hs * V, -v.roll_damping, -(v.roll_stiffness - ms * GRAVITY * hs)],
        [0.0, 0.0, 1.0, 0.0]])
    force = np.array([2 * kf, 2 * lf * kf, 0.0, 0.0])
    return np.linalg.solve(mass, stiff), np.linalg.solve(mass, force)


def steady_state_gains(vehicle: VehicleParams, speed: float) -> dict[str, float]:
    """Steady-state responses per radian of road-wheel angle at ``speed`` [m/s].

    Keys: ``beta`` [rad/rad], ``yaw_rate`` [1/s], ``roll`` [rad/rad], ``ay`` [m/s² per rad],
    ``curvature`` [1/m per rad] and ``ltr`` [1/rad] (MODEL.md's LTR formula).
    """
    a, b = linear_matrices(vehicle, speed)
    x = -np.linalg.solve(a, b)
    ay = speed * x[1]
    v = vehicle
    ltr = 2.0 * (v.roll_stiffness * x[3] + v.sprung_mass * v.roll_center_height * ay) / (
        v.mass * GRAVITY * v.track_width)
    return {"beta": float(x[0]), "yaw_rate": float(x[1]), "roll": float(x[3]), "ay": float(ay),
            "curvature": float(x[1] / speed), "ltr": float(ltr)}


def lift_lateral_acceleration(vehicle: VehicleParams) -> float:
    """Steady lateral acceleration [m/s²] at which MODEL.md's LTR reaches 1 (wheel lift)."""
    v = vehicle
    gradient = v.sprung_mass * v.roll_moment_arm / (
        v.roll_stiffness - v.sprung_mass * GRAVITY * v.roll_moment_arm)
    per_ay = 2.0 * (v.roll_stiffness * gradient + v.sprung_mass * v.roll_center_height) / (
        v.mass * GRAVITY * v.track_width)
    return 1.0 / per_ay
