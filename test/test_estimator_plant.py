"""Estimator acceptance on the nonlinear truth plant (a model the filter does not share)."""

import pytest
from conftest import ESTIMATE_ONLY
from plant_runs import simulation

from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant.accuracy import ALTERNATIVES, roll_accuracy

ROLL_LIMIT_DEG = {"lane_change_80": 0.15, "lane_change_120": 0.15, "steady_turn": 0.15,
                  "normal_driving": 0.15, "fishhook": 0.3}
BETA_LIMIT_DEG = {"lane_change_80": 0.3, "lane_change_120": 0.3}


@pytest.fixture(scope="module")
def accuracy():
    """Accuracy figures per (preset, scenario), computed once for the module."""
    return {(p, s): roll_accuracy(simulation(s, p, seed=1), PRESETS[p],
                                  prediction_config=ESTIMATE_ONLY)
            for p in PRESETS for s in ROLL_LIMIT_DEG}


@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("scenario", sorted(ROLL_LIMIT_DEG))
def test_roll_and_side_slip_accuracy(accuracy, preset, scenario):
    acc = accuracy[(preset, scenario)]
    assert acc["active_fraction"] > 0.9
    assert acc["filter_roll"] <= ROLL_LIMIT_DEG[scenario], acc
    if scenario in BETA_LIMIT_DEG:
        assert acc["filter_beta"] <= BETA_LIMIT_DEG[scenario], acc


@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("scenario", sorted(ROLL_LIMIT_DEG))
def test_filter_never_worse_than_the_alternatives(accuracy, preset, scenario):
    acc = accuracy[(preset, scenario)]
    for name in ALTERNATIVES:
        assert acc["filter_roll"] <= acc[name], (name, acc)


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_filter_beats_the_best_alternative_by_30_percent_on_the_fishhook(accuracy, preset):
    acc = accuracy[(preset, "fishhook")]
    assert acc["filter_roll"] <= 0.7 * acc["best_alternative"], acc


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_banked_road_lean_is_estimated(preset):
    """On a 4 degree bank the body leans to the low side (0.32 / 1.25 degrees).

    Quasi-static roll is exact there up to the accelerometer bias; the filter's bank state
    must get the lean as well as that, not put the bank into the bias.
    """
    acc = roll_accuracy(simulation("banked_straight", preset, seed=1), PRESETS[preset],
                        prediction_config=ESTIMATE_ONLY)
    assert acc["filter_roll"] <= 0.9 * acc["quasi_static"], acc
    for name in ALTERNATIVES:
        assert acc["filter_roll"] <= acc[name], (name, acc)
