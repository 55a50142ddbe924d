"""The mismatch family: plants that differ from the configuration a user would type in.

The filter is configured with a nominal vehicle (a preset); the plant is that vehicle with one
parameter off, a cab-mounted IMU, or a low-speed manoeuvre the 3-DOF model was not made for.
Shared by ``benchmarks/bench_estimator.py``, ``benchmarks/bench_load_estimation.py`` and the
tests, so every one of them runs the same cases. Plain plant code (no filter imports).

Parameter cases (:data:`PARAMETER_CASES`, each on ``normal_driving``): roll stiffness ±40 %,
roll moment arm h_s ±30 %, cornering stiffness of both axles ±30 %, sprung mass ±20 %, roll
damping ×0.5 / ×2. How a factor is applied (:func:`off_nominal`):

- ``roll_moment_arm``: the roll inertia about the roll axis moves with it,
  ``I_phi' = I_phi - m_s h_s² + m_s h_s'²`` (the same body, its CG higher or lower);
- ``sprung_mass``: a heavier or lighter payload of the same shape: total mass, sprung mass,
  yaw and roll inertia all scale by the factor (the presets have no unsprung mass);
- ``cornering_stiffness``: front and rear tyres alike;
- ``roll_stiffness``, ``roll_damping``: the field alone.

Cab cases (:data:`CAB_CASES`): the nominal vehicle with the IMU on an air-suspended cab
(:mod:`.cab`), cab roll gradient 0.4-1.5 deg/(m/s²), cab roll mode 1.5-3 Hz, on
``normal_driving`` and on six low-speed turns (errors after 30 s of driving). Low-speed cases
(:data:`LOW_SPEED_SCENARIOS`): 3-8 m/s, radius 10-30 m, from rest to rest
(:func:`.scenarios.low_speed_turns`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Optional

from ..model.vehicle import VehicleParams
from .cab import CabConfig
from .scenarios import LOW_SPEED_TIMES, Scenario, low_speed_turns

#: Factors of :func:`off_nominal` that the family applies, one at a time.
FACTORS: tuple[str, ...] = ("roll_stiffness", "roll_moment_arm", "cornering_stiffness",
                            "sprung_mass", "roll_damping")

#: (name, factor field, factor): the parameter cases.
PARAMETER_CASES: tuple[tuple[str, str, float], ...] = (
    ("K_phi -40%", "roll_stiffness", 0.6), ("K_phi +40%", "roll_stiffness", 1.4),
    ("h_s -30%", "roll_moment_arm", 0.7), ("h_s +30%", "roll_moment_arm", 1.3),
    ("K_f,r -30%", "cornering_stiffness", 0.7), ("K_f,r +30%", "cornering_stiffness", 1.3),
    ("m_s -20%", "sprung_mass", 0.8), ("m_s +20%", "sprung_mass", 1.2),
    ("C_phi x0.5", "roll_damping", 0.5), ("C_phi x2", "roll_damping", 2.0),
)

#: (name, cab): cab-mounted IMU cases, spanning the roll gradient and mode of real cabs. The
#: gradient is per m/s² of the frame's lateral specific force ``a_y + g sin(phi)``; per m/s² of
#: a_y it is 1.08 times that on the unloaded preset and 1.31 times on the loaded one (its
#: frame rolls 1.82 deg/(m/s²)), so the three span 0.43-1.5 deg/(m/s²) of a_y.
CAB_CASES: tuple[tuple[str, CabConfig], ...] = (
    ("cab 0.4deg 3Hz", CabConfig(roll_gradient=math.radians(0.4), frequency=3.0)),
    ("cab 0.8deg 2Hz", CabConfig(roll_gradient=math.radians(0.8), frequency=2.0)),
    ("cab 1.15deg 1.5Hz", CabConfig(roll_gradient=math.radians(1.15), frequency=1.5)),
)

#: Low-speed manoeuvres: (speed [m/s], radius [m]) spanning 3-8 m/s and 10-30 m.
LOW_SPEED: tuple[tuple[float, float], ...] = ((3.0, 10.0), (5.0, 13.0), (8.0, 30.0))
LOW_SPEED_SCENARIOS: tuple[Scenario, ...] = tuple(low_speed_turns(v, r) for v, r in LOW_SPEED)

#: Scenario of the parameter and cab cases, and the time [s] from which errors count.
DRIVING = "normal_driving"
SETTLE = 30.0
#: The cab cases' low-speed manoeuvre: six 90 deg left turns at 5 m/s on R 13 m from rest (the
#: issue's recording: tight turns at 3-6 m/s), so that errors can count after 30 s of driving
#: (:data:`CAB_LOW_SPEED_SINCE`: the standstill at the start plus :data:`SETTLE`), as the
#: acceptance has it, and still cover turns; the whole run is reported too.
CAB_LOW_SPEED = low_speed_turns(5.0, 13.0, turns=6)
CAB_LOW_SPEED_SINCE = LOW_SPEED_TIMES["rest"] + SETTLE


def off_nominal(vehicle: VehicleParams, name: str, factor: float) -> VehicleParams:
    """``vehicle`` with parameter group ``name`` (one of :data:`FACTORS`) times ``factor``."""
    if not math.isfinite(factor) or factor <= 0.0:
        raise ValueError(f"mismatch factor for {name} = {factor} must be finite and > 0")
    v = vehicle
    if name == "roll_moment_arm":
        h = v.roll_moment_arm * factor
        inertia = v.roll_inertia + v.sprung_mass * (h * h - v.roll_moment_arm ** 2)
        return v.with_values(roll_moment_arm=h, roll_inertia=inertia)
    if name == "sprung_mass":
        return v.with_values(mass=v.mass * factor, sprung_mass=v.sprung_mass * factor,
                             yaw_inertia=v.yaw_inertia * factor,
                             roll_inertia=v.roll_inertia * factor)
    if name == "cornering_stiffness":
        return v.with_values(front_cornering_stiffness=v.front_cornering_stiffness * factor,
                             rear_cornering_stiffness=v.rear_cornering_stiffness * factor)
    if name in ("roll_stiffness", "roll_damping"):
        return v.with_values(**{name: getattr(v, name) * factor})
    raise ValueError(f"mismatch parameter {name!r} is unknown; choose one of {FACTORS}")


@dataclass(frozen=True)
class MismatchCase:
    """One plant of the family for a configured (nominal) vehicle.

    ``plant`` is the truth vehicle, ``scenario`` what it drives, ``cab`` the cab of a
    cab-mounted IMU (None: IMU on the frame) and ``since`` [s] the time from which errors
    count (after the learning a user's first drive allows).
    """

    group: str
    name: str
    plant: VehicleParams
    scenario: Scenario | str
    cab: Optional[CabConfig] = None
    since: float = 0.0


def family(nominal: VehicleParams, groups: tuple[str, ...] = ("parameter", "cab", "low_speed")
           ) -> Iterator[MismatchCase]:
    """Yield the cases of ``groups`` (``parameter``, ``cab``, ``low_speed``) for ``nominal``."""
    if "parameter" in groups:
        for name, field_name, factor in PARAMETER_CASES:
            yield MismatchCase("parameter", name, off_nominal(nominal, field_name, factor),
                               DRIVING, since=SETTLE)
    if "cab" in groups:
        for name, cab in CAB_CASES:
            yield MismatchCase("cab", name, nominal, DRIVING, cab, since=SETTLE)
            yield MismatchCase("cab", f"{name} {CAB_LOW_SPEED.name} x6", nominal,
                               CAB_LOW_SPEED, cab, since=CAB_LOW_SPEED_SINCE)
    if "low_speed" in groups:
        for scenario in LOW_SPEED_SCENARIOS:
            yield MismatchCase("low_speed", scenario.name, nominal, scenario)
