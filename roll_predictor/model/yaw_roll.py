"""Continuous linear 3-DOF yaw-roll model of Takano et al. (2003).

State ``x = [beta, r, phi_dot, phi]`` (side slip at the CG [rad], yaw rate [rad/s], roll rate
[rad/s], roll angle [rad]) and input ``u = delta`` (front road-wheel angle [rad], > 0 left).
Frames and signs follow REP-103 / ISO 8855: x forward, y left, z up; ``phi > 0`` is right side
down, so a steady left turn gives ``r > 0`` and ``phi > 0``.

The equations are written in mass-matrix form ``M x' = K x + F u`` (paper Eqs. 1-8 with the
roll-yaw product of inertia ``I_xz`` kept general) and solved for ``A = M^-1 K``,
``B = M^-1 F`` (paper Eq. 9). The model has ``1/V`` terms and is not valid near standstill.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .vehicle import GRAVITY, VehicleParams

#: State names in order, as used in JSON output and CSV columns.
STATE_NAMES: tuple[str, ...] = ("beta", "r", "phi_dot", "phi")
BETA, R, PHI_DOT, PHI = range(4)

#: Paper's coupling-term names ``a_ij`` (row i, column j) and input terms ``b_i``.
_SYMBOLS = ("beta", "r", "phi_dot", "phi")
COUPLING_NAMES: tuple[str, ...] = tuple(
    f"a_{row}_{col}" for row in ("beta", "r", "phi") for col in _SYMBOLS
) + ("b_beta", "b_r", "b_phi")


def _check_speed(speed: float) -> float:
    speed = float(speed)
    if not math.isfinite(speed) or speed <= 0.0:
        raise ValueError(f"speed = {speed} m/s: the 3-DOF model needs a finite speed > 0")
    return speed


def mass_matrix(p: VehicleParams, speed: float) -> np.ndarray:
    """Mass matrix M(V) of ``M x' = K x + F u`` (4x4)."""
    v = _check_speed(speed)
    mh = p.sprung_mass * p.roll_moment_arm
    ixz = p.roll_yaw_product_of_inertia
    return np.array([
        [p.mass * v, 0.0, -mh, 0.0],
        [0.0, p.yaw_inertia, -ixz, 0.0],
        [-mh * v, -ixz, p.roll_inertia, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ])


def stiffness_matrix(p: VehicleParams, speed: float) -> np.ndarray:
    """Right-hand-side matrix K(V) of ``M x' = K x + F u`` (4x4)."""
    v = _check_speed(speed)
    kf, kr = p.front_cornering_stiffness, p.rear_cornering_stiffness
    lf, lr = p.cg_to_front_axle, p.cg_to_rear_axle
    ef, er = p.front_roll_steer, p.rear_roll_steer
    mh = p.sprung_mass * p.roll_moment_arm
    return np.array([
        [-2 * (kf + kr), -2 * (lf * kf - lr * kr) / v - p.mass * v, 0.0, 2 * (kf * ef + kr * er)],
        [-2 * (lf * kf - lr * kr), -2 * (lf**2 * kf + lr**2 * kr) / v, 0.0,
         2 * (lf * kf * ef - lr * kr * er)],
        [0.0, mh * v, -p.roll_damping, -(p.roll_stiffness - mh * GRAVITY)],
        [0.0, 0.0, 1.0, 0.0],
    ])


def input_vector(p: VehicleParams) -> np.ndarray:
    """Input vector F of ``M x' = K x + F u`` (4,)."""
    kf = p.front_cornering_stiffness
    return np.array([2 * kf, 2 * p.cg_to_front_axle * kf, 0.0, 0.0])


def continuous_matrices(p: VehicleParams, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Return A (4x4) and B (4,) of ``x' = A x + B delta`` at forward ``speed`` [m/s]."""
    m = mass_matrix(p, speed)
    rhs = np.column_stack([stiffness_matrix(p, speed), input_vector(p)])
    sol = np.linalg.solve(m, rhs)
    return sol[:, :4], sol[:, 4]


def lateral_acceleration_row(p: VehicleParams, speed: float) -> tuple[np.ndarray, float]:
    """Row ``c`` and feed-through ``d`` with ``a_y = c x + d delta`` [m/s²].

    ``a_y = V (beta' + r)`` is the lateral acceleration of the reference point on the roll axis
    below the CG (body frame, level road).
    """
    a, b = continuous_matrices(p, speed)
    return ay_row(a, b, speed)


def ay_row(a: np.ndarray, b: np.ndarray, speed: float) -> tuple[np.ndarray, float]:
    """Return ``(c, d)`` with ``a_y = V (beta' + r) = c x + d delta`` from continuous A, B.

    ``A`` may be augmented with further states after ``[beta, r, phi_dot, phi]``; ``c`` then
    has one entry per state.
    """
    c = speed * a[BETA]
    c[R] += speed
    return c, float(speed * b[BETA])


def coupling_terms(p: VehicleParams, speed: float) -> dict[str, float]:
    """Return the paper's named coupling terms ``a_ij`` and input terms ``b_i``."""
    a, b = continuous_matrices(p, speed)
    rows = {"beta": BETA, "r": R, "phi": PHI_DOT}  # the roll equation is the phi_dot row
    terms = {f"a_{name}_{col}": float(a[i, j])
             for name, i in rows.items() for j, col in enumerate(_SYMBOLS)}
    terms.update(b_beta=float(b[BETA]), b_r=float(b[R]), b_phi=float(b[PHI_DOT]))
    return terms


@dataclass(frozen=True)
class SteadyState:
    """Steady-state gains of the linear model at one speed (constant steer).

    Attributes:
        yaw_rate_gain: r / delta [1/s].
        sideslip_gain: beta / delta [rad/rad].
        lateral_acceleration_gain: a_y / delta [m/s² per rad].
        roll_gain: phi / delta [rad/rad].
        roll_gradient: phi / a_y [rad per m/s²] (= m_s h_s / (K_phi - m_s g h_s)).
        sideslip_gradient: beta / a_y [rad per m/s²].
        understeer_gradient: d(delta)/d(a_y) - L/V² [rad per m/s²] (> 0 understeer).
    """

    yaw_rate_gain: float
    sideslip_gain: float
    lateral_acceleration_gain: float
    roll_gain: float
    roll_gradient: float
    sideslip_gradient: float
    understeer_gradient: float

    def to_dict(self) -> dict[str, float]:
        """Plain mapping of the gains."""
        return asdict(self)


def steady_state(p: VehicleParams, speed: float) -> SteadyState:
    """Steady-state response to a unit constant steer at ``speed`` [m/s]."""
    a, b = continuous_matrices(p, speed)
    x = -np.linalg.solve(a, b)
    ay = speed * x[R]  # beta' = 0 in steady state
    return SteadyState(
        yaw_rate_gain=float(x[R]), sideslip_gain=float(x[BETA]),
        lateral_acceleration_gain=float(ay), roll_gain=float(x[PHI]),
        roll_gradient=float(x[PHI] / ay), sideslip_gradient=float(x[BETA] / ay),
        understeer_gradient=float(1.0 / ay - p.wheelbase / speed**2),
    )


def eigenvalues(p: VehicleParams, speed: float) -> np.ndarray:
    """Eigenvalues of A [1/s], sorted by real part then imaginary part."""
    a, _ = continuous_matrices(p, speed)
    ev = np.linalg.eigvals(a)
    return ev[np.lexsort((ev.imag, ev.real))]


def steady_roll_gradient(p: VehicleParams) -> float:
    """Closed-form steady roll gradient phi/a_y = m_s h_s / (K_phi - m_s g h_s) [rad per m/s²]."""
    mh = p.sprung_mass * p.roll_moment_arm
    return mh / (p.roll_stiffness - mh * GRAVITY)
