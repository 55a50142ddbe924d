"""Linear analysis of one vehicle at one speed: matrices, coupling terms, gains, modes.

:func:`analyze` gathers what :mod:`roll_predictor.model` computes into one JSON-ready report
(state order ``beta, r, phi_dot, phi``; SI units, radians) and :func:`format_report` renders it
as labelled text tables. Used by ``roll-predictor analyze``; no rclpy.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .manoeuvres import unit_sine_offsets
from .vehicle import VehicleParams
from .yaw_roll import (
    STATE_NAMES,
    continuous_matrices,
    coupling_terms,
    eigenvalues,
    steady_roll_gradient,
    steady_state,
)

#: Lane change of the paper's experiment: lateral offset [m] within a travel [m].
LANE_CHANGE_OFFSET = 3.6
LANE_CHANGE_LENGTH = 50.0

_PER_MPS2 = "per m/s^2"


def mode(eig: complex) -> dict[str, float]:
    """Eigenvalue [1/s] with natural frequency |lambda| [rad/s], [Hz] and damping ratio [-]."""
    wn = abs(eig)
    zeta = -eig.real / wn if wn > 0.0 else math.nan
    return {"real": float(eig.real), "imag": float(eig.imag), "natural_frequency": float(wn),
            "natural_frequency_hz": float(wn / (2.0 * math.pi)), "damping_ratio": float(zeta)}


def steady_state_report(vehicle: VehicleParams, speed: float) -> dict[str, float]:
    """Steady-state gains (SI, radians) plus the gradients in degrees per m/s²."""
    gains = steady_state(vehicle, speed).to_dict()
    for key in ("roll_gradient", "sideslip_gradient", "understeer_gradient"):
        gains[f"{key}_deg"] = math.degrees(gains[key])
    gains["roll_gradient_closed_form"] = steady_roll_gradient(vehicle)
    return gains


def lane_change_report(vehicle: VehicleParams, speed: float) -> dict[str, float]:
    """Sine-steer amplitude [deg] for the 3.6 m / 50 m lane change, two ways of reading it."""
    at_end, settled = unit_sine_offsets(vehicle, speed, LANE_CHANGE_LENGTH)
    return {"offset": LANE_CHANGE_OFFSET, "length": LANE_CHANGE_LENGTH,
            "amplitude_deg_settled_offset": math.degrees(LANE_CHANGE_OFFSET / settled),
            "amplitude_deg_offset_at_length": math.degrees(LANE_CHANGE_OFFSET / at_end)}


def analyze(vehicle: VehicleParams, speed: float, source: str = "") -> dict[str, Any]:
    """JSON-ready linear analysis of ``vehicle`` at forward ``speed`` [m/s]."""
    a, b = continuous_matrices(vehicle, speed)
    return {
        "vehicle_source": source,
        "vehicle": vehicle.to_dict(),
        "speed": float(speed),
        "states": list(STATE_NAMES),
        "A": a.tolist(),
        "B": b.tolist(),
        "coupling": coupling_terms(vehicle, speed),
        "steady_state": steady_state_report(vehicle, speed),
        "eigenvalues": [mode(complex(e)) for e in eigenvalues(vehicle, speed)],
        "lane_change": lane_change_report(vehicle, speed),
    }


def _matrix_table(title: str, rows: np.ndarray, columns: tuple[str, ...]) -> list[str]:
    lines = [title, " " * 9 + "".join(f"{c:>13}" for c in columns)]
    for name, row in zip(STATE_NAMES, np.atleast_2d(rows)):
        lines.append(f"{name:<9}" + "".join(f"{v:13.5g}" for v in row))
    return lines


def _steady_lines(ss: dict[str, float]) -> list[str]:
    rows = [
        ("yaw-rate gain r/delta", f"{ss['yaw_rate_gain']:.5g} 1/s"),
        ("side-slip gain beta/delta", f"{ss['sideslip_gain']:.5g} rad/rad"),
        ("lateral-acceleration gain a_y/delta",
         f"{ss['lateral_acceleration_gain']:.5g} m/s^2 per rad"),
        ("roll gain phi/delta", f"{ss['roll_gain']:.5g} rad/rad"),
        ("roll gradient phi/a_y", f"{ss['roll_gradient']:.5g} rad {_PER_MPS2} = "
                                  f"{ss['roll_gradient_deg']:.4g} deg {_PER_MPS2}"),
        ("side-slip gradient beta/a_y", f"{ss['sideslip_gradient']:.5g} rad {_PER_MPS2} = "
                                        f"{ss['sideslip_gradient_deg']:.4g} deg {_PER_MPS2}"),
        ("understeer gradient", f"{ss['understeer_gradient']:.5g} rad {_PER_MPS2} = "
                                f"{ss['understeer_gradient_deg']:.4g} deg {_PER_MPS2}"),
    ]
    return [f"  {name:<37}{value}" for name, value in rows]


def _mode_lines(modes: list[dict[str, float]]) -> list[str]:
    lines = [f"  {'real [1/s]':>12}{'imag [1/s]':>12}{'wn [rad/s]':>12}{'fn [Hz]':>10}"
             f"{'zeta':>8}"]
    for m in modes:
        lines.append(f"  {m['real']:12.5g}{m['imag']:12.5g}{m['natural_frequency']:12.5g}"
                     f"{m['natural_frequency_hz']:10.4g}{m['damping_ratio']:8.3f}")
    return lines


def format_report(report: dict[str, Any]) -> str:
    """Human-readable text of an :func:`analyze` report."""
    speed = report["speed"]
    lane = report["lane_change"]
    lines = [f"vehicle: {report['vehicle_source']}   speed: {speed:.6g} m/s "
             f"({speed * 3.6:.5g} km/h)",
             "state x = [beta, r, phi_dot, phi] (rad, rad/s), input delta (rad, road wheel)", ""]
    lines += _matrix_table("A (x' = A x + B delta):", np.array(report["A"]), STATE_NAMES)
    lines += [""] + _matrix_table("B:", np.array(report["B"])[:, None], ("delta",))
    lines += ["", "coupling terms (paper Eq. 9; a_phi_* is the roll-acceleration row):"]
    lines += [f"  {k:<17}{v:13.5g}" for k, v in report["coupling"].items()]
    lines += ["", "steady state (constant steer):"] + _steady_lines(report["steady_state"])
    lines += ["", "eigenvalues:"] + _mode_lines(report["eigenvalues"])
    lines += ["", f"sine-steer lane change, {lane['offset']} m over {lane['length']} m:",
              f"  amplitude {lane['amplitude_deg_settled_offset']:.3g} deg for the settled "
              f"offset, {lane['amplitude_deg_offset_at_length']:.3g} deg to reach it at "
              f"{lane['length']} m"]
    return "\n".join(lines)
