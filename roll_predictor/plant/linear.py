"""Linear 3-DOF reference values the scenario drivers need (feed-forward steering, lift).

Thin views of :mod:`roll_predictor.model` and :mod:`roll_predictor.load_transfer`: the drivers
steer the plant with the linear model's steady gains, which does not make the plant's dynamics
share the filter's model (the plant integrates its own nonlinear equations).
"""

from __future__ import annotations

from ..model.load_transfer import static_ltr
from ..model.vehicle import VehicleParams
from ..model.yaw_roll import steady_roll_gradient, steady_state


def steady_state_gains(vehicle: VehicleParams, speed: float) -> dict[str, float]:
    """Steady-state responses per radian of road-wheel angle at ``speed`` [m/s].

    Keys: ``beta`` [rad/rad], ``yaw_rate`` [1/s], ``roll`` [rad/rad], ``ay`` [m/s² per rad],
    ``curvature`` [1/m per rad] and ``ltr`` [1/rad] (MODEL.md's LTR formula in a steady turn).
    """
    ss = steady_state(vehicle, speed)
    ay = ss.lateral_acceleration_gain
    return {"beta": ss.sideslip_gain, "yaw_rate": ss.yaw_rate_gain, "roll": ss.roll_gain,
            "ay": ay, "curvature": ss.yaw_rate_gain / speed,
            "ltr": float(static_ltr(vehicle, ay, ss.roll_gain))}


def lift_lateral_acceleration(vehicle: VehicleParams) -> float:
    """Steady lateral acceleration [m/s²] at which MODEL.md's LTR reaches 1 (wheel lift)."""
    return 1.0 / float(static_ltr(vehicle, 1.0, steady_roll_gradient(vehicle)))
