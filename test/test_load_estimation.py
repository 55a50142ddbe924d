"""Online learning of the truck: configuration, pipeline acceptance, uncertainty, rebuild."""

import math

import numpy as np
import pytest

plant = pytest.importorskip("roll_predictor.plant")

from conftest import ESTIMATE_ONLY  # noqa: E402
from plant_runs import core_run, simulation  # noqa: E402

from roll_predictor.learning.roll_adaptation import make_learner  # noqa: E402
from roll_predictor.learning.settings import LoadEstimationConfig  # noqa: E402
from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.offline import lead_times  # noqa: E402
from roll_predictor.plant.accuracy import rmse_deg  # noqa: E402

LOADED, UNLOADED = PRESETS["paper_loaded"], PRESETS["paper_unloaded"]
ENABLED = LoadEstimationConfig(enabled=True)  # the configured truck adapted


def _run(name, truth, configured, enabled=True, seed=0, config=ENABLED, prediction=None):
    """Return the shared core run (plant_runs): with the defaults it is the acceptance's."""
    config = config if enabled else LoadEstimationConfig(enabled=False)
    return core_run(name, truth, configured, seed, prediction, config)


def _roll_rmse(run, since):
    late = run["t"] >= since
    return rmse_deg(run["phi"][late], run["truth_roll"][late])


# --------------------------------------------------------------------------- configuration


@pytest.mark.parametrize("change, field", [
    ({"forgetting_time": -1.0}, "forgetting_time"),
    ({"min_roll_moment_arm": 1.0, "max_roll_moment_arm": 0.9}, "min_roll_moment_arm"),
    ({"band_low": 2.0, "band_high": 1.0}, "band_low"),
    ({"update_period": float("nan")}, "update_period"), ({"enabled": "yes"}, "enabled"),
    ({"stiffness_prior_std": 0.0}, "stiffness_prior_std"),
])
def test_config_rejects_bad_values_naming_the_parameter(change, field):
    with pytest.raises(ValueError, match=f"load_estimation.{field}"):
        LoadEstimationConfig(**change)


def test_config_from_mapping_rejects_unknown_names():
    assert LoadEstimationConfig.from_mapping({"enabled": True}).enabled
    with pytest.raises(ValueError, match="unknown load_estimation"):
        LoadEstimationConfig.from_mapping({"forgeting_time": 10.0})


def test_chassis_mounting_is_rejected():
    from roll_predictor.estimation.measurement import ImuMounting
    with pytest.raises(ValueError, match="roll-rate"):
        make_learner(ENABLED, LOADED, ImuMounting("chassis"))


# --------------------------------------------------------------------------- pipeline


def test_default_learning_keeps_a_right_configuration_and_disabled_reports_the_configured_arm():
    off = _run("fishhook", "paper_loaded", "paper_loaded", enabled=False)
    default = core_run("fishhook", "paper_loaded")  # the default settings: learning on
    for name in ("phi", "ltr", "time_to_rollover", "level"):
        np.testing.assert_array_equal(off[name], default[name])
    assert np.all(off["roll_moment_arm"] == LOADED.roll_moment_arm)
    assert np.all(np.isnan(off["roll_moment_arm_std"]))
    assert np.isfinite(default["roll_moment_arm_std"][-1])


@pytest.mark.parametrize("configured", ["paper_unloaded", "paper_loaded"])
def test_straight_driving_neither_drifts_nor_shrinks_the_uncertainty(configured):
    # a minute of straight (the soak of any length: bench_load_estimation.py --straight-minutes)
    run = _run("long_straight_60", "paper_loaded", configured, prediction=ESTIMATE_ONLY)
    active = run["active"]
    h, std = run["roll_moment_arm"][active], run["roll_moment_arm_std"][active]
    assert np.ptp(h) == 0.0
    assert h[0] == pytest.approx(PRESETS[configured].roll_moment_arm, rel=1e-9)
    assert np.all(std >= std[0])


def test_the_horizon_period_changes_no_estimate():
    """What ESTIMATE_ONLY relies on: learning, rebuilds and estimates ignore the horizon."""
    shipped = _run("lane_change_80", "paper_loaded", "paper_unloaded")
    rare = _run("lane_change_80", "paper_loaded", "paper_unloaded", prediction=ESTIMATE_ONLY)
    assert np.ptp(shipped["roll_moment_arm"]) > 0.0  # it learned (and rebuilt)
    for name in ("beta", "r", "phi_dot", "phi", "phi_std", "ay", "ltr", "ltr_std", "nis",
                 "accel_bias", "model_blend", "active", "roll_moment_arm",
                 "roll_moment_arm_std"):
        np.testing.assert_array_equal(rare[name], shipped[name], err_msg=name)


def test_loaded_fishhook_still_warns_critical_a_second_ahead():
    leads = lead_times(_run("fishhook", "paper_loaded", "paper_loaded"), 0.9)
    assert np.isfinite(leads["t_limit"])
    assert leads["critical"] >= 1.0, leads


@pytest.mark.parametrize("name, preset", [
    ("straight", "paper_loaded"), ("straight", "paper_unloaded"),
    ("normal_driving", "paper_loaded"), ("normal_driving", "paper_unloaded"),
    ("lane_change_80", "paper_unloaded"),
])
def test_no_warning_with_load_estimation(name, preset):
    run = _run(name, preset, preset)
    assert run["active"].mean() > 0.9
    assert run["level"].max() == 0


# --------------------------------------------------------------------------- uncertainty feed


def test_roll_moment_noise_psd_is_the_roll_variance_of_a_moment_error():
    from roll_predictor.estimation.estimator import roll_moment_noise_psd
    from roll_predictor.model.vehicle import GRAVITY
    std, force = 500.0, 2.0  # kg m, m/s²
    q = roll_moment_noise_psd(LOADED, std, force)
    stiffness = LOADED.roll_stiffness - LOADED.sprung_mass * GRAVITY * LOADED.roll_moment_arm
    # stationary roll variance q / (2 C K') = that of the held moment error, (std force / K')²
    assert q / (2 * LOADED.roll_damping * stiffness) == pytest.approx((std * force
                                                                       / stiffness) ** 2)
    assert roll_moment_noise_psd(LOADED, std, 0.0) == 0.0


def test_filter_roll_moment_noise_widens_roll_and_only_in_turns():
    from roll_predictor.estimation.estimator import RollEstimator
    est = RollEstimator(LOADED)
    est.predict(0.01, 20.0, 0.0)
    before = est.P.copy()
    est.add_roll_moment_noise(0.0, 0.01)
    np.testing.assert_array_equal(est.P, before)
    est.add_roll_moment_noise(1.0e6, 0.01)
    assert est.P[2, 2] > before[2, 2] and est.P[3, 3] >= before[3, 3]
    np.testing.assert_array_equal(est.P[6:, 6:], before[6:, 6:])  # biases untouched


def test_prediction_spread_and_exceedance_grow_with_the_roll_moment_uncertainty():
    from roll_predictor.model.yaw_roll import steady_state
    from roll_predictor.prediction.horizon import Predictor
    predictor = Predictor(LOADED)
    speed, delta = 20.0, 0.06
    ss = steady_state(LOADED, predictor.horizon_model(speed).step.speed)
    turn = delta * np.array([ss.sideslip_gain, ss.yaw_rate_gain, 0.0, ss.roll_gain, 0.0, 0.0])
    p0 = np.diag([1e-5, 1e-5, 1e-5, 1e-5, 1e4, 1e4])
    preds = [predictor.predict(turn, p0, speed, delta, moment_std=std)
             for std in (0.0, 300.0, 1500.0)]
    default = predictor.predict(turn, p0, speed, delta)
    # a turn whose predicted mean LTR stays below the limit: more spread, more probability (a
    # mean beyond the limit would get less: the crossing is then less certain)
    assert 0.3 < np.abs(default.ltr_mean).max() < predictor.config.ltr_limit
    np.testing.assert_array_equal(preds[0].ltr_std, default.ltr_std)  # 0: unchanged
    for low, high in zip(preds, preds[1:]):
        np.testing.assert_array_equal(low.ltr_mean, high.ltr_mean)  # the means do not move
        assert low.ltr_std[0] == high.ltr_std[0]  # the current LTR: the filter's covariance
        assert np.all(high.ltr_std[1:] > low.ltr_std[1:])
        assert np.all(high.roll_std[1:] > low.roll_std[1:])
        assert high.exceedance_probability >= low.exceedance_probability
    assert preds[-1].exceedance_probability > preds[0].exceedance_probability
    straight = [predictor.predict(np.zeros(6), p0, speed, 0.0, moment_std=std)
                for std in (0.0, 1500.0)]
    np.testing.assert_allclose(straight[1].ltr_std, straight[0].ltr_std)  # no turn, no effect


# --------------------------------------------------------------------------- incremental rebuild


class _CountingFilter:
    """Stand-in filter that counts the steps replayed on it."""

    def __init__(self):
        self.x, self.P, self.active, self.steps = np.zeros(10), np.eye(10), False, 0

    def snapshot(self):
        from roll_predictor.estimation.estimator import FilterState
        return FilterState(self.x.copy(), self.P.copy(), self.active)

    def resume(self, state):
        self.x, self.P, self.active = state.x.copy(), np.eye(10), True

    def predict(self, dt, speed, delta):
        self.steps += 1
        return True

    def update(self, z, std):
        pass


def test_rebuild_of_30_s_at_1_khz_replays_at_most_the_bound_per_step():
    from roll_predictor.learning.adaptation import FilterHistory, Rebuild
    history = FilterHistory(30.0)
    history.checkpoint(_CountingFilter())
    step = (0.001, 20.0, 0.0, {"roll_rate": 0.0}, None)
    for _ in range(29_999):
        history.record(step)
    assert history.state is not None and len(history.steps) == 29_999  # a 1 kHz backlog
    bound = ENABLED.rebuild_steps_per_update
    rebuild = Rebuild(_CountingFilter(), history, bound)
    per_step, live_steps = [], 0
    while not rebuild.done:
        rebuild.push(step)  # the live filter goes on
        live_steps += 1
        before = rebuild.shadow.steps
        rebuild.advance()
        per_step.append(rebuild.shadow.steps - before)
        assert rebuild.replayed == per_step[-1]
    assert max(per_step) == bound
    assert rebuild.shadow.steps == 29_999 + live_steps  # everything, exactly once
    assert live_steps == math.ceil(29_999 / (bound - 1))  # caught up in 1.25 s at 1 kHz


def test_incremental_rebuild_ends_in_the_state_of_the_synchronous_replay():
    from roll_predictor.estimation.estimator import RollEstimator
    from roll_predictor.learning.adaptation import FilterHistory, Rebuild
    rng = np.random.default_rng(0)
    steps = [(0.01, 20.0, 0.02 * math.sin(0.05 * k),
              {"yaw_rate": float(rng.normal(0, 0.01)), "roll_rate": float(rng.normal(0, 0.01)),
               "lateral_accel": float(rng.normal(0, 0.3))}, None) for k in range(400)]
    history = FilterHistory(30.0)
    live = RollEstimator(UNLOADED)
    live.predict(0.01, 20.0, 0.0)
    history.checkpoint(live)
    for s in steps[:300]:
        history.record(s)
    incremental = Rebuild(RollEstimator(LOADED), history, 7)
    synchronous = Rebuild(RollEstimator(LOADED), history, 10_000)
    for s in steps[300:]:
        incremental.push(s)
        synchronous.push(s)
        assert incremental.replayed <= 7
        incremental.advance()
    synchronous.advance()
    assert incremental.done and synchronous.done
    np.testing.assert_array_equal(incremental.shadow.x, synchronous.shadow.x)
    np.testing.assert_array_equal(incremental.shadow.P, synchronous.shadow.P)


def test_pipeline_rebuilds_in_bounded_steps_while_learning():
    from roll_predictor.offline import events, feed
    from roll_predictor.pipeline import RollPipeline
    bound = 10
    config = LoadEstimationConfig(enabled=True, rebuild_steps_per_update=bound)
    pipeline = RollPipeline(UNLOADED, prediction=ESTIMATE_ONLY, load_estimation=config)
    replayed, started, finished, was = [], 0, 0, None
    for t, name, value in events(simulation("normal_driving", "paper_loaded", 1)):
        if feed(pipeline, t, name, value) is None:
            continue
        replayed.append(pipeline.adaptation.replayed)
        now = pipeline.adaptation.rebuild
        started += now is not None and now is not was
        finished += was is not None and now is None and pipeline.adaptation.replayed > 0
        was = now
    replayed = np.array(replayed)
    assert replayed.max() == bound  # backlogs beyond the bound were spread over steps
    assert started >= 2 and finished >= 2  # the rejection and the end of its turn
    assert replayed.sum() > 700  # the first backlog alone is 7 s of 100 Hz steps
