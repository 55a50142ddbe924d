"""Faults of issue 15 through the real node: in-process rclpy publishers and subscriptions.

Fault classes of :data:`roll_predictor.faults.FAULTS` are published into the node; its
``~/prediction`` and ``~/state`` messages are compared with the core's clean run and the
plant's truth (recovery within 2 s), and ``/diagnostics`` must name the cause.
"""

import math
from functools import lru_cache
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from test_node import STRAIGHT, T0, _drive, _level, make_harness  # noqa: E402,F401

from roll_predictor import faults  # noqa: E402
from roll_predictor.offline import events, feed  # noqa: E402
from roll_predictor.pipeline import RollPipeline  # noqa: E402
from roll_predictor.plant import simulate  # noqa: E402
from roll_predictor.ros import conversions as cv  # noqa: E402
from roll_predictor.vehicle import PRESETS  # noqa: E402

WINDOW = (7.0, 12.5)  # s of normal_driving published to the node
START = 9.0  # s, fault start


@lru_cache(maxsize=1)
def _window_events():
    sim = simulate("normal_driving", PRESETS["paper_loaded"], seed=0)
    return sim, [(T0 + t, n, v) for t, n, v in events(sim) if WINDOW[0] <= t < WINDOW[1]]


def _publish(h, samples):
    for t, name, value in samples:
        if name == "steering":
            h.steering(t, value)
        elif name == "speed":
            h.speed(t, value)
        else:
            h.imu(t, *value)
    h.spin_until(lambda: len(h.out["prediction"]) == sum(n == "imu" for _, n, _ in samples),
                 what="all outputs")


def _node_steps(h):
    """Step-like records (t, active, state, ltr, warning_level) from the node's messages."""
    phi = {cv.stamp_seconds(m.header.stamp): cv.state_from_message(m)["phi"]
           for m in h.out["state"]}
    steps = []
    for msg in h.out["prediction"]:
        p = cv.parse_prediction(msg)
        state = np.array([0.0, 0.0, 0.0, phi.get(p["stamp"], math.nan)])
        steps.append(SimpleNamespace(t=p["stamp"], active=p["active"] == 1.0, state=state,
                                     ltr=p["ltr"], warning_level=int(p["warning_level"])))
    return steps


NODE_FAULTS = [f for f in faults.FAULTS if f.name in (
    "steering ±3 rad, 2 s", "gyro x 1e12, 0.5 s", "in range: roll rate 1.5 rad/s, 1 s")]


@pytest.mark.parametrize("fault", NODE_FAULTS, ids=lambda f: f.name)
def test_fault_classes_recover_within_2_s_through_the_node(make_harness, fault):  # noqa: F811 (fixture)
    sim, samples = _window_events()
    truth = {**sim.truth, "t": np.asarray(sim.truth["t"]) + T0}
    core = RollPipeline(PRESETS["paper_loaded"])
    clean = [s for t, n, v in samples if (s := feed(core, t, n, v)) is not None]
    h = make_harness(steering="joint_state", speed="twist_stamped")
    _publish(h, list(faults.inject(samples, fault, T0 + START)))
    result = faults.recovery(clean, _node_steps(h), T0 + START, T0 + START + fault.duration,
                             truth)
    assert result.recovery_time <= 2.0, result
    assert not h.node.errors
    health = h.node.pipeline.health[fault.input]  # /diagnostics: the sim-time tests below
    if fault.input == "steering":
        assert "road-wheel angle -3 rad outside ±1 rad" in health.last_drop
    elif "in range" in fault.name:
        assert "roll_rate" in health.last_drop and health.dropped["inconsistent channel"] > 0
    else:
        assert health.dropped["out-of-range roll_rate"] == 51


def test_steering_of_3_rad_is_named_while_it_lasts(make_harness):  # noqa: F811 (fixture)
    h = make_harness(sim_time=True, diagnostics_period=60.0)
    t = _drive(h, T0, 50)
    for i in range(60):
        t += 0.01
        h.set_clock(t)
        h.steering(t, 3.0 if i % 2 else -3.0)
        h.speed(t, 20.0)
        h.imu(t, *STRAIGHT)
    d = h.diagnostics()
    assert _level(d["steering input"]) == "STALE"
    assert "road-wheel angle 3 rad outside ±1 rad" in d["steering input"].message
    assert "steering rejected (road-wheel angle 3 rad outside ±1 rad)" in d["filter"].message
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 0.0
    _drive(h, t + 0.01, 10)
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0


def test_imu_stamps_in_the_future_are_named(make_harness):  # noqa: F811 (fixture)
    h = make_harness(steering="float64", speed="float64", sim_time=True, diagnostics_period=60.0)
    h.set_clock(T0)
    for i in range(30):
        t = T0 + 0.01 * i
        h.set_clock(t)
        h.steering(t, 0.0)
        h.speed(t, 20.0)
        h.imu(t + 3600.0, *STRAIGHT)
    d = h.diagnostics()
    assert _level(d["imu input"]) == "WARN"
    assert "3.6e+03 s ahead of the node clock" in d["imu input"].message
    assert "IMU stamps 3.6e+03 s ahead of the clock" in d["filter"].message
    assert "steering missing" not in d["filter"].message


def test_min_speed_rule_at_start_and_at_run_time(make_harness, ros_context):  # noqa: F811 (fixture)
    from roll_predictor.ros.node import RollPredictorNode

    with pytest.raises(ValueError, match="prediction.min_speed = 4.0 m/s must not exceed"):
        RollPredictorNode(context=ros_context,
                          parameter_overrides=[Parameter("prediction.min_speed", value=4.0)])
    h = make_harness()
    result = h.node.set_parameters([Parameter("prediction.min_speed", value=4.0)])[0]
    assert not result.successful and "filter.min_speed" in result.reason
    assert h.node.set_parameters_atomically([Parameter("filter.min_speed", value=4.0),
                                             Parameter("prediction.min_speed",
                                                       value=4.0)]).successful


def test_backward_jump_is_one_parameter(make_harness):  # noqa: F811 (fixture)
    h = make_harness(backward_jump=5.0)
    p = h.node.pipeline
    assert p.inputs.backward_jump == 5.0 and p.warning.backward_jump == 5.0
    assert not h.node.has_parameter("warning.backward_jump")
    assert h.node.set_parameters([Parameter("backward_jump", value=2.0)])[0].successful
    assert p.inputs.backward_jump == 2.0 and p.warning.backward_jump == 2.0


def test_filter_rate_and_missing_samples_at_1khz(make_harness):  # noqa: F811 (fixture)
    h = make_harness(sim_time=True, diagnostics_period=60.0, **{"filter.rate": 100.0})
    h.set_clock(T0)
    n_out, t = len(h.out["prediction"]), T0
    for i in range(400):
        if i % 10 == 7:
            continue  # lost samples: 10 %
        t = T0 + 0.001 * i
        if i % 10 == 0:
            h.set_clock(t)
            h.steering(t, 0.0)
            h.speed(t, 20.0)
        h.imu(t, *STRAIGHT, expect_output=False)
    h.spin_until(lambda: len(h.out["prediction"]) >= n_out + 38, what="averaged steps")
    assert len(h.out["prediction"]) - n_out <= 41  # one step per 10 ms, not per sample
    d = h.diagnostics()
    values = {kv.key: kv.value for kv in d["imu input"].values}
    assert float(values["observed rate [Hz]"]) == pytest.approx(1000.0, rel=0.05)
    assert int(values["missing (stamp gaps)"]) >= 38
    assert _level(d["imu input"]) == "WARN" and "missing" in d["imu input"].message
    assert not h.node.errors and not sum(h.node.pipeline.health["imu"].dropped.values())


def test_a_linalg_error_resets_without_a_callback_error(make_harness):  # noqa: F811 (fixture)
    h = make_harness(sim_time=True, diagnostics_period=60.0)
    p = h.node.pipeline
    t = _drive(h, T0, 30)

    def singular(*args, **kwargs):
        raise np.linalg.LinAlgError("Singular matrix")
    p.estimator.update = singular
    h.set_clock(t + 0.01)
    h.steering(t + 0.01, 0.0)
    h.speed(t + 0.01, 20.0)
    h.imu(t + 0.01, *STRAIGHT)
    del p.estimator.update
    t = _drive(h, t + 0.02, 10)
    h.set_clock(t)
    d = h.diagnostics()
    assert not h.node.errors
    assert "divergence (linear algebra): Singular matrix" in d["filter"].message
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0
