"""A manoeuvre after a warm-up of normal driving is the same manoeuvre (plant.warm_up)."""

import math

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from roll_predictor.plant.warm_up import STRAIGHTEN, with_warm_up  # noqa: E402
from roll_predictor.vehicle import PRESETS  # noqa: E402

WARM = 30.0


@pytest.mark.parametrize("scenario", ["lane_change_80", "fishhook"])
def test_manoeuvre_after_the_warm_up_is_the_cold_one(scenario):
    vehicle = PRESETS["paper_loaded"]
    cold = plant.simulate(scenario, vehicle).truth
    warm = plant.simulate(with_warm_up(scenario, WARM), vehicle).truth
    before, after = warm["t"] < WARM, warm["t"] >= WARM
    # the warm-up is real driving: turns and speed changes before a straight end
    assert np.max(np.abs(warm["ay"][before])) > 0.5
    assert np.ptp(warm["speed"][before]) > 1.0
    straight = before & (warm["t"] >= WARM - 0.5 * STRAIGHTEN)
    assert np.max(np.abs(warm["ltr"][straight])) < 0.01
    # then the manoeuvre on its own clock, steer and load transfer as from a standing start
    t = warm["t"][after] - WARM
    for name, tol in (("steer", 1e-3), ("ltr", 0.01), ("speed", 1e-6)):
        again = np.interp(cold["t"], t, warm[name][after])
        assert np.max(np.abs(again - cold[name])) <= tol, name


def test_lane_holding_driver_lays_its_lane_from_the_handover():
    vehicle = PRESETS["paper_unloaded"]
    cold = plant.simulate("lane_change_80", vehicle).truth
    warm = plant.simulate(with_warm_up("lane_change_80", WARM), vehicle).truth
    tail = warm["t"] >= warm["t"][-1] - 1.0  # well after the driver took over
    assert abs(warm["steer"][tail][-1] - cold["steer"][-1]) < math.radians(0.05)


def test_too_short_a_warm_up_is_refused():
    with pytest.raises(ValueError, match="warm-up duration"):
        with_warm_up("fishhook", STRAIGHTEN)
