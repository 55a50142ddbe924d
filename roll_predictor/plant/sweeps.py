"""Severity sweeps that straddle the rollover limit, for any truck on any plant.

The rollovers trucks have: a decreasing-radius off-ramp taken too fast (the driver follows the
curve; the speed rises from too fast to far too fast), a J-turn, a steer-and-over-correct, and
the fishhook, double lane change and lane change, each as a sweep of one severity (road-wheel
amplitude, or speed on the ramp).

A severity is a factor times a *base*: the amplitude whose linear steady turn at the sweep's
speed reaches :func:`~.linear.lift_lateral_acceleration` of the configured truck (MODEL.md's
wheel-lift lateral acceleration), or on the ramp the speed at which its tightest radius asks
for that lateral acceleration. :func:`limit_factor` finds, on the plant itself, the factor at
which the run's peak |LTR| reaches the limit (0.9; geometric bisection); a sweep is that factor
times :data:`AROUND` (two runs below the limit, three above, up to far beyond it). Where a plant
does not reach the limit up to :data:`MAX_FACTOR` or :data:`MAX_AMPLITUDE` (a truck that
slides before it rolls: the unloaded preset on the project's plant at friction 0.9 peaks at
|LTR| 0.62-0.86), the sweep is :data:`UNREACHED` and does not straddle; the benchmark prints
each run's peak. Units SI (rad, m/s).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Optional

from ..model.vehicle import VehicleParams
from .dynamics import AUX_INDEX, PlantConfig
from .kinds import make_plant
from .linear import lift_lateral_acceleration, steady_state_gains
from .scenarios import (
    FISHHOOK_SPEED,
    KMH,
    OFF_RAMP,
    Scenario,
    double_lane_change,
    fishhook,
    j_turn,
    lane_change,
    off_ramp,
    over_correct,
)

#: Sweep speeds [m/s] of the amplitude sweeps.
SPEEDS: dict[str, float] = {"fishhook": FISHHOOK_SPEED, "j_turn": 70.0 * KMH,
                            "over_correct": 70.0 * KMH, "double_lane_change": 80.0 * KMH,
                            "lane_change": 80.0 * KMH}
#: The sweeps and their severity (what the factor scales).
SEVERITY: dict[str, str] = {"off_ramp": "speed", "j_turn": "amplitude",
                            "over_correct": "amplitude", "fishhook": "amplitude",
                            "double_lane_change": "amplitude", "lane_change": "amplitude"}
#: Factors of a sweep's runs relative to the one that reaches the limit.
AROUND: tuple[float, ...] = (0.8, 0.9, 1.1, 1.25, 1.5)
#: Factors of a sweep whose plant does not reach the limit.
UNREACHED: tuple[float, ...] = (0.8, 1.2, 1.6, 2.0, 2.5)
#: Bracket [low, high] of :func:`limit_factor`'s search and its relative tolerance; the
#: search also stops at a road-wheel amplitude of MAX_AMPLITUDE [rad].
MIN_FACTOR, MAX_FACTOR, FACTOR_TOLERANCE = 0.25, 5.0, 0.03
MAX_AMPLITUDE = math.radians(40.0)
SWEEP_NAMES: tuple[str, ...] = tuple(SEVERITY)


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its sweep, index, factor and severity (rad, or m/s on the ramp)."""

    sweep: str
    index: int
    factor: float
    severity: float

    @property
    def label(self) -> str:
        """Run name: the sweep and its severity in deg or km/h."""
        if self.sweep == "off_ramp":
            return f"off_ramp_{self.severity / KMH:.0f}kmh"
        return f"{self.sweep}_{math.degrees(self.severity):.1f}deg"

    def scenario(self) -> Scenario:
        """Return the run's scenario."""
        if self.sweep == "off_ramp":
            return off_ramp(self.severity, name=self.label)
        speed = SPEEDS[self.sweep]
        if self.sweep in ("double_lane_change", "lane_change"):
            make = double_lane_change if self.sweep == "double_lane_change" else lane_change
            return make(speed, amplitude=self.severity, name=self.label)
        make = {"fishhook": fishhook, "j_turn": j_turn, "over_correct": over_correct}[self.sweep]
        return make(self.severity, speed, name=self.label)


def lift_amplitude(vehicle: VehicleParams, speed: float) -> float:
    """Road-wheel angle [rad] of the linear steady turn at ``speed`` that lifts a wheel."""
    return lift_lateral_acceleration(vehicle) / steady_state_gains(vehicle, speed)["ay"]


def severity(name: str, vehicle: VehicleParams, factor: float) -> float:
    """Severity [rad or m/s] of sweep ``name`` at ``factor`` times its base (module docstring)."""
    _check(name)
    if name == "off_ramp":
        return math.sqrt(factor * lift_lateral_acceleration(vehicle) * OFF_RAMP["radius_end"])
    return factor * lift_amplitude(vehicle, SPEEDS[name])


def peak_ltr(name: str, vehicle: VehicleParams, config: Any, factor: float) -> float:
    """Peak |LTR| of sweep ``name``'s run at ``factor`` on the plant ``config`` selects."""
    run = SweepRun(name, 0, factor, severity(name, vehicle, factor))
    rec, rolled, _ = make_plant(vehicle, config).run(
        run.scenario().build(vehicle, 0, config), {"all": (5, 0)})
    if rolled:
        return 1.0
    left, right = AUX_INDEX["n_left"], AUX_INDEX["n_right"]
    return max(abs(a[right] - a[left]) / (a[right] + a[left]) for a in rec["all"])


@functools.lru_cache(maxsize=64)
def limit_factor(name: str, vehicle: VehicleParams, config: Any,
                 limit: float = 0.9) -> Optional[float]:
    """Factor at which sweep ``name``'s peak |LTR| reaches ``limit`` on the plant (cached).

    Geometric bisection in [MIN_FACTOR, MAX_FACTOR] (amplitudes up to MAX_AMPLITUDE) to
    FACTOR_TOLERANCE; None if the plant does not reach the limit there.
    """
    lo, hi = MIN_FACTOR, MAX_FACTOR
    if name != "off_ramp":
        hi = min(hi, MAX_AMPLITUDE / lift_amplitude(vehicle, SPEEDS[name]))
    if peak_ltr(name, vehicle, config, hi) < limit:
        return None
    while hi / lo > 1.0 + FACTOR_TOLERANCE:
        mid = math.sqrt(lo * hi)
        if peak_ltr(name, vehicle, config, mid) >= limit:
            hi = mid
        else:
            lo = mid
    return hi


def sweep(name: str, vehicle: VehicleParams, config: Any = PlantConfig(),
          factors: tuple[float, ...] | None = None) -> list[SweepRun]:
    """Return the runs of sweep ``name`` for ``vehicle`` on the plant ``config`` selects.

    Least severe first; ``factors``: the runs' factors instead of ``AROUND`` x
    :func:`limit_factor` (no search).
    """
    _check(name)
    if factors is None:
        base = limit_factor(name, vehicle, config)
        factors = UNREACHED if base is None else tuple(base * f for f in AROUND)
    return [SweepRun(name, i, f, severity(name, vehicle, f)) for i, f in enumerate(factors)]


def _check(name: str) -> None:
    if name not in SEVERITY:
        raise ValueError(f"sweep {name!r} is unknown; choose one of {list(SWEEP_NAMES)}")
