"""Acceptance: the held-steer lead rule and monotonicity on short sweeps of both plants.

Three runs per sweep straddling |LTR| 0.9 (fixed factors of the configured truck's linear
lift amplitude, from ``plant.sweeps.limit_factor``'s search on each plant: paper_loaded
fishhook 1.35, J-turn 1.48; CommonRoad truck fishhook about 0.75, J-turn about 0.82); the full
sweeps are ``benchmarks/bench_prediction.py --sweeps --plant both``. The shipped core runs with
the configured truck (on the CommonRoad plant its equivalent linear parameters); the held plant
is forked every 0.05 s. Where the shipped prediction fails a rule today the test is an expected
failure with the measured reason, so that a prediction that passes shows up (strict).
"""

import functools

import pytest

from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant import PlantConfig
from roll_predictor.plant.sweep_evaluation import run_leads, sweep_monotonicity
from roll_predictor.plant.sweeps import sweep
from roll_predictor.prediction.horizon import PredictionConfig

FACTORS = {("ours", "fishhook"): (1.2, 1.5, 1.9), ("ours", "j_turn"): (1.3, 1.6, 1.9),
           ("commonroad", "fishhook"): (0.6, 0.8, 1.0),
           ("commonroad", "j_turn"): (0.7, 0.85, 1.0)}


def _truck(plant):
    if plant == "ours":
        return PRESETS["paper_loaded"], PlantConfig()
    pytest.importorskip("vehiclemodels")
    from roll_predictor.plant.commonroad import CommonRoadConfig, commonroad_vehicle

    return commonroad_vehicle(), CommonRoadConfig()


@functools.lru_cache(maxsize=None)
def _leads(plant, name):
    vehicle, config = _truck(plant)
    return [run_leads(run, vehicle, vehicle, config, fork_period=0.05)
            for run in sweep(name, vehicle, config, FACTORS[(plant, name)])]


CASES = [pytest.param("ours", "fishhook", id="ours-fishhook"),
         pytest.param("ours", "j_turn", id="ours-j_turn"),
         pytest.param("commonroad", "fishhook", id="commonroad-fishhook"),
         pytest.param("commonroad", "j_turn", id="commonroad-j_turn")]


@pytest.mark.parametrize("plant, name", CASES)
def test_the_short_sweeps_straddle_the_limit(plant, name):
    peaks = [r.peak for r in _leads(plant, name)]
    assert min(peaks) < 0.9 <= max(peaks), peaks


LEAD_XFAIL = {
    ("ours", "fishhook"): "measured: fishhook_7.6deg (peak 0.85) caution where the held plant "
                          "never crosses within 2 s; fishhook_9.5deg critical 0.98 s before "
                          "it crosses within 1.2 s (early, on the first steer)",
    ("ours", "j_turn"): "measured: j_turn_7.7deg (peak 0.86) caution and critical where the "
                        "held plant never crosses within their times; j_turn_9.5deg critical "
                        "0.18 s early",
    ("commonroad", "fishhook"): "measured: fishhook_3.5deg caution and critical 0.08 s before "
                                "the held plant crosses within their times (early)",
}


@pytest.mark.parametrize("plant, name", [
    pytest.param(*c.values, id=c.id,
                 marks=[pytest.mark.xfail(strict=True, reason=LEAD_XFAIL[c.values])]
                 if c.values in LEAD_XFAIL else [])
    for c in CASES])
def test_lead_rule_on_every_run(plant, name):
    failing = {r.label: {k: c.reason for k, c in r.checks.items() if not c.ok}
               for r in _leads(plant, name) if not all(c.ok for c in r.checks.values())}
    assert not failing


@pytest.mark.parametrize("plant, name", CASES)
def test_a_more_severe_run_never_warns_later(plant, name):
    violations = sweep_monotonicity(_leads(plant, name), PredictionConfig().period)
    assert violations == {"caution": [], "critical": []}
