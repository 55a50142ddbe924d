"""Held-steer lead rule and monotonicity of the shipped warnings over severity sweeps.

For a sweep run (:mod:`roll_predictor.plant.sweeps`) on a plant: simulate it, run the core the
node runs (:func:`roll_predictor.offline.run_core`) with the *configured* truck, and fork the
plant with the steering held (:mod:`roll_predictor.plant.oracle`) to find, per warning level,
the first instant at which the held plant crosses |LTR| ``prediction.ltr_limit`` within the
level's time (a warning before it is false) and within that time less
:data:`~roll_predictor.plant.oracle.LEAD_MARGIN` (the warning is due: it must come within
:data:`~roll_predictor.plant.oracle.LEAD_LAG` after it on a run that reaches the limit). Over a
sweep, a more severe run must not get its first caution or critical later than a less severe
one (tolerance one ``prediction.period``). Forks are made only as far as they can change a
verdict (up to the later of the prediction's first warning and the run's crossing), so a check
costs far less than a full oracle comparison. Offline evaluation only; SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ..model.vehicle import VehicleParams
from ..offline import first_time, run_core
from ..prediction.horizon import PredictionConfig
from ..prediction.warning import WarningConfig
from . import SimulationResult, simulate
from .oracle import (
    LEAD_MARGIN,
    HeldSteerOracle,
    LeadCheck,
    first_crossings,
    fork_window,
    lead_check,
    monotonicity_violations,
)
from .sweeps import SweepRun

LEVELS = {"caution": 1, "critical": 2}


@dataclass(frozen=True)
class RunLeads:
    """Lead checks of one sweep run: its name, factor, peak |LTR|, and a check per level."""

    label: str
    factor: float
    peak: float
    t_limit: float
    checks: dict[str, LeadCheck]


def run_leads(run: SweepRun, configured: VehicleParams, plant_vehicle: VehicleParams,
              config: Any, fork_period: float = 0.05,
              prediction_config: Optional[PredictionConfig] = None,
              warning_config: Optional[WarningConfig] = None) -> RunLeads:
    """Simulate one run, run the core and check the lead rule (module docstring).

    ``configured``: the truck the core is configured with; ``plant_vehicle`` and ``config``:
    the plant's (``config`` selects the plant).
    """
    pcfg = prediction_config or PredictionConfig()
    wcfg = warning_config or WarningConfig()
    scenario = run.scenario()
    result = simulate(scenario, plant_vehicle, config=config)
    core = run_core(result, configured, prediction_config=pcfg, warning_config=wcfg)
    return leads_of(run, result, core, plant_vehicle, config, fork_period, pcfg, wcfg)


def leads_of(run: SweepRun, result: SimulationResult, core: dict[str, np.ndarray],
             plant_vehicle: VehicleParams, config: Any, fork_period: float,
             pcfg: PredictionConfig, wcfg: WarningConfig) -> RunLeads:
    """Check the lead rule on a simulated run and its core output (see :func:`run_leads`)."""
    truth = result.truth
    limit = pcfg.ltr_limit
    t_limit = first_time(truth["t"], np.abs(truth["ltr"]) >= limit)
    reaches = math.isfinite(t_limit)
    firsts = {name: first_time(core["t"], core["level"] >= level)
              for name, level in LEVELS.items()}
    times = {"caution": wcfg.caution_time, "critical": wcfg.critical_time}
    thresholds, until = {}, {}
    for name, first in firsts.items():
        # far enough to place an early warning's held-plant crossing and a late one's due
        ends = [t for t in (first + fork_period, t_limit) if math.isfinite(t)]
        horizon_end = max(ends) if ends else -math.inf
        thresholds[f"{name}_earliest"] = times[name]
        thresholds[f"{name}_due"] = times[name] - LEAD_MARGIN
        until[f"{name}_earliest"] = horizon_end
        until[f"{name}_due"] = horizon_end
    oracle = HeldSteerOracle(run.scenario(), plant_vehicle, config,
                             horizon=wcfg.caution_time, limit=limit)
    found = first_crossings(oracle, result, fork_window(result, fork_period), thresholds,
                            until)
    checks = {name: lead_check(name, firsts[name], found[f"{name}_earliest"],
                               found[f"{name}_due"], reaches, fork_period)
              for name in LEVELS}
    return RunLeads(run.label, run.factor, float(np.max(np.abs(truth["ltr"]))), t_limit,
                    checks)


def sweep_monotonicity(runs: list[RunLeads], tolerance: float) -> dict[str, list[str]]:
    """Per level, the violating pairs of a sweep (least severe first) as ``"a > b"`` labels."""
    out = {}
    for name in LEVELS:
        pairs = monotonicity_violations([r.checks[name].first for r in runs], tolerance)
        out[name] = [f"{runs[j].label} later than {runs[i].label}" for i, j in pairs]
    return out
