"""Acceptance of estimator + predictor + warning logic on the nonlinear truth plant."""

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from plant_runs import core_run  # noqa: E402

from roll_predictor.offline import lead_times  # noqa: E402


def test_loaded_fishhook_warns_critical_a_second_ahead_and_caution_earlier():
    run = core_run("fishhook", "paper_loaded")  # the default settings, seed 0
    leads = lead_times(run, 0.9)
    assert np.isfinite(leads["t_limit"]), "the fishhook must drive the plant's LTR past 0.9"
    assert leads["critical"] >= 1.0, leads
    assert leads["caution"] >= leads["critical"], leads
    # The prediction beats the reactive threshold on the current estimate.
    t = run["t"]
    reactive = t[np.flatnonzero(np.abs(run["ltr"]) >= 0.9)[0]]
    assert leads["t_limit"] - reactive < leads["critical"]


@pytest.mark.parametrize("name, preset", [
    ("straight", "paper_loaded"), ("straight", "paper_unloaded"),
    ("normal_driving", "paper_loaded"), ("normal_driving", "paper_unloaded"),
    ("lane_change_80", "paper_unloaded"),
], ids=["straight-loaded", "straight-unloaded", "normal-loaded", "normal-unloaded",
        "lane_change_80-unloaded"])
def test_no_warning(name, preset):
    run = core_run(name, preset)
    assert run["active"].mean() > 0.9
    assert run["level"].max() == 0, (
        f"warning at t={run['t'][np.argmax(run['level'] > 0)]:.2f} s; min time to rollover "
        f"{np.nanmin(run['time_to_rollover'])}, max probability "
        f"{np.nanmax(run['exceedance_probability']):.3f}")
