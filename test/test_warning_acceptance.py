"""Acceptance of estimator + predictor + warning logic on the nonlinear truth plant."""

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from roll_predictor.offline import lead_times, run_core  # noqa: E402
from roll_predictor.vehicle import PRESETS  # noqa: E402

LOADED, UNLOADED = PRESETS["paper_loaded"], PRESETS["paper_unloaded"]


def _run(name, vehicle, seed=0):
    return run_core(plant.simulate(name, vehicle, seed=seed), vehicle)


def test_loaded_fishhook_warns_critical_a_second_ahead_and_caution_earlier():
    run = _run("fishhook", LOADED)
    leads = lead_times(run, 0.9)
    assert np.isfinite(leads["t_limit"]), "the fishhook must drive the plant's LTR past 0.9"
    assert leads["critical"] >= 1.0, leads
    assert leads["caution"] >= leads["critical"], leads
    # The prediction beats the reactive threshold on the current estimate.
    t = run["t"]
    reactive = t[np.flatnonzero(np.abs(run["ltr"]) >= 0.9)[0]]
    assert leads["t_limit"] - reactive < leads["critical"]


@pytest.mark.parametrize("name, vehicle", [
    ("straight", LOADED), ("straight", UNLOADED), ("normal_driving", LOADED),
    ("normal_driving", UNLOADED), ("lane_change_80", UNLOADED),
], ids=["straight-loaded", "straight-unloaded", "normal-loaded", "normal-unloaded",
        "lane_change_80-unloaded"])
def test_no_warning(name, vehicle):
    run = _run(name, vehicle)
    assert run["active"].mean() > 0.9
    assert run["level"].max() == 0, (
        f"warning at t={run['t'][np.argmax(run['level'] > 0)]:.2f} s; min time to rollover "
        f"{np.nanmin(run['time_to_rollover'])}, max probability "
        f"{np.nanmax(run['exceedance_probability']):.3f}")
