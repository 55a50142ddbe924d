"""A manoeuvre after a warm-up of normal driving is the same manoeuvre (plant.warm_up)."""

import functools
import math

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from plant_runs import simulation  # noqa: E402

from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.plant.oracle import fork_window  # noqa: E402
from roll_predictor.plant.warm_up import STRAIGHTEN, with_warm_up  # noqa: E402

WARM = 30.0


@functools.lru_cache(maxsize=None)
def _runs(scenario, preset):
    """Simulate the scenario on the preset from a standing start and after the warm-up."""
    vehicle = PRESETS[preset]
    return (simulation(scenario, preset),
            plant.simulate(with_warm_up(scenario, WARM), vehicle))


@pytest.mark.parametrize("scenario, preset", [("lane_change_80", "paper_loaded"),
                                              ("fishhook", "paper_loaded"),
                                              ("lane_change_80", "paper_unloaded")])
def test_manoeuvre_after_the_warm_up_is_the_cold_one(scenario, preset):
    cold, warm = (r.truth for r in _runs(scenario, preset))
    before, after = warm["t"] < WARM, warm["t"] >= WARM
    # the warm-up is real driving: turns and speed changes before a straight end
    assert np.max(np.abs(warm["ay"][before])) > 0.5
    assert np.ptp(warm["speed"][before]) > 1.0
    straight = before & (warm["t"] >= WARM - 0.5 * STRAIGHTEN)
    assert np.max(np.abs(warm["ltr"][straight])) < 0.01
    # then the manoeuvre on its own clock, steer and load transfer as from a standing start
    # (the lane-holding driver at the end lays its lane out from the handover)
    t = warm["t"][after] - WARM
    for name, tol in (("steer", math.radians(0.05)), ("ltr", 0.01), ("speed", 1e-6)):
        again = np.interp(cold["t"], t, warm[name][after])
        assert np.max(np.abs(again - cold[name])) <= tol, name


def test_forks_of_a_warm_run_are_the_manoeuvres_own():
    cold, warm = _runs("lane_change_80", "paper_loaded")
    own = fork_window(cold, 0.4)
    shifted = fork_window(warm, 0.4, start=WARM) - WARM
    assert len(own) > 10 and own.shape == shifted.shape
    assert np.allclose(shifted, own, atol=0.011)  # one 100 Hz sample
    assert fork_window(warm, 0.4)[0] < WARM  # without start the warm-up's turns count


def test_too_short_a_warm_up_is_refused():
    with pytest.raises(ValueError, match="warm-up duration"):
        with_warm_up("fishhook", STRAIGHTEN)
