"""Low-speed estimate: the kinematic filter blended in below filter.min_speed.

Inactive only at standstill, no step at the switch, and the switch visible in /diagnostics.
"""

import math
from collections import Counter

import numpy as np
import pytest

from roll_predictor.estimation.estimator import (
    KINEMATIC_SPEED_RATIO,
    EstimatorConfig,
    FilterNoise,
    kinematic_model,
    model_blend,
)
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.model.yaw_roll import BETA, R
from roll_predictor.offline import run_core
from roll_predictor.pipeline import RollPipeline
from roll_predictor.plant import SensorConfig, simulate
from roll_predictor.plant.accuracy import MOVING_SPEED, rmse_deg
from roll_predictor.plant.scenarios import (
    CosineSegments,
    Manoeuvre,
    Scenario,
    constant,
    low_speed_turns,
)
from roll_predictor.ros.diagnostics import DiagnosticsReporter, FilterStats

LOADED = PRESETS["paper_loaded"]


def test_model_blend_is_a_smooth_step_between_the_speeds():
    cfg = EstimatorConfig()
    low = KINEMATIC_SPEED_RATIO * cfg.min_speed
    speeds = np.linspace(0.0, 2.0 * cfg.min_speed, 2001)
    w = np.array([model_blend(v, cfg) for v in speeds])
    assert w[speeds <= low].max() == 0.0 and w[speeds >= cfg.min_speed].min() == 1.0
    assert np.all(np.diff(w) >= 0.0)
    assert np.abs(np.diff(w)).max() < 2.0 * (speeds[1] - speeds[0]) / (cfg.min_speed - low)
    with pytest.raises(ValueError, match="filter.standstill_speed"):
        EstimatorConfig(min_speed=1.0, standstill_speed=1.5)


def test_kinematic_model_steady_state_is_rolling_without_slip():
    speed, delta = 2.0, 0.3
    a, b, _ = kinematic_model(LOADED, speed, FilterNoise())
    x = np.linalg.solve(a[:2, :2], -b[:2] * delta)  # steady beta, r
    assert x[R] == pytest.approx(speed * delta / LOADED.wheelbase)
    assert x[BETA] == pytest.approx(LOADED.cg_to_rear_axle * x[R] / speed)


def _speed_sweep(v0: float, v1: float, radius: float) -> Scenario:
    """Constant steer for ``radius`` while the speed sweeps v0 -> v1 -> v0 [m/s] (30 s)."""

    def build(vehicle, seed=0, config=None):
        delta = math.atan(vehicle.wheelbase / radius)
        speed = CosineSegments([(3.0, v0), (15.0, v1), (27.0, v0)])
        return Manoeuvre("speed_sweep", 30.0, speed, lambda t, s, v: delta if t > 1.0 else 0.0,
                         constant(0.0))

    return Scenario("speed_sweep", "speed sweep on a circle", build)


def test_switch_between_models_leaves_no_step_in_the_roll():
    """On a 12 m circle the speed sweeps 1 -> 4.5 -> 1 m/s, without a step in the roll.

    The model goes kinematic -> blended -> 3-DOF and back while the roll follows.
    """
    result = simulate(_speed_sweep(1.0, 4.5, 12.0), LOADED, seed=3)
    run = run_core(result, LOADED)
    settled = run["t"] > 5.0
    assert run["active"][1:].all()  # the first sample only starts the clock
    blend = run["model_blend"][settled]
    assert blend.min() == 0.0 and blend.max() == 1.0
    err = rmse_deg(run["phi"][settled], run["truth_roll"][settled])
    assert err < 0.25
    steps = np.degrees(np.abs(np.diff(run["phi"][settled])))
    truth_steps = np.degrees(np.abs(np.diff(run["truth_roll"][settled])))
    assert steps.max() < 0.06 and steps.max() < truth_steps.max() + 0.05
    # no prediction below prediction.min_speed, but the estimate stays published
    slow = run["speed"] < 2.5
    assert np.isnan(run["ltr"][slow]).all() and np.isfinite(run["phi"][slow]).all()


def test_walking_pace_turns_are_estimated_from_rest_to_rest():
    result = simulate(low_speed_turns(1.5, 10.0, turns=2), LOADED, seed=1)
    run = run_core(result, LOADED)
    speed = np.interp(run["t"], result.truth["t"], result.truth["speed"])
    moving = speed > MOVING_SPEED
    assert run["active"][moving].mean() >= 0.95
    assert not run["active"][speed == 0.0].any()  # inactive at standstill
    counted = moving & run["active"]
    assert rmse_deg(run["phi"][counted], run["truth_roll"][counted]) < 0.3
    assert np.degrees(np.max(run["truth_roll"])) > 0.5  # the turns do roll the truck


def test_diagnostics_show_the_low_speed_model():
    pipeline = RollPipeline(LOADED)
    reporter, stats = DiagnosticsReporter("rp"), FilterStats()
    for k in range(50):
        t = 0.01 * k
        pipeline.on_speed(t, 1.0)
        pipeline.on_steering(t, 0.0)
        stats.add(pipeline.on_imu(t, np.zeros(3), np.array([0.0, 0.0, 9.81])))
    filt = next(s for s in reporter.statuses(0.5, pipeline, {}, Counter(), stats)
                if s.name.endswith("filter"))
    values = {kv.key: kv.value for kv in filt.values}
    assert values["model"] == "kinematic" and values["dynamic model share"] == "0"
    assert "kinematic low-speed model" in filt.message
    for k in range(50, 60):
        t = 0.01 * k
        pipeline.on_speed(t, 0.0)
        stats.add(pipeline.on_imu(t, np.zeros(3), np.array([0.0, 0.0, 9.81])))
    filt = next(s for s in reporter.statuses(0.6, pipeline, {}, Counter(), stats)
                if s.name.endswith("filter"))
    assert filt.message.startswith("inactive: speed below minimum (standstill)")
    assert {kv.key: kv.value for kv in filt.values}["model"] == "inactive"


def test_sensor_noise_free_kinematic_roll_matches_the_gravity_term():
    """Fully kinematic (1.2 m/s): the roll is what the gravity term shows.

    Whatever the configured roll stiffness (here half the real one).
    """
    soft = LOADED.with_values(roll_stiffness=0.5 * LOADED.roll_stiffness)
    result = simulate(low_speed_turns(1.2, 10.0, turns=1), LOADED, seed=0,
                      sensors=SensorConfig(noise=False))
    run = run_core(result, soft)
    kin = run["active"] & (run["model_blend"] == 0.0) & (run["t"] > 8.0)
    assert kin.sum() > 500
    assert rmse_deg(run["phi"][kin], run["truth_roll"][kin]) < 0.1
