"""Faults of issue 15 through the real node: in-process rclpy publishers and subscriptions.

Fault classes of :data:`roll_predictor.faults.FAULTS` are published into the node; its
``~/prediction`` and ``~/state`` messages are compared with the core's clean run and the
plant's truth (recovery within 2 s), and ``/diagnostics`` must name the cause.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("rclpy")

from plant_runs import simulation  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from test_node import STRAIGHT, T0, _drive, _level, feed_1khz, make_harness  # noqa: E402,F401

from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.offline import events, feed  # noqa: E402
from roll_predictor.pipeline import RollPipeline  # noqa: E402
from roll_predictor.plant import faults  # noqa: E402
from roll_predictor.ros import conversions as cv  # noqa: E402

WINDOW = (7.0, math.inf)  # s of normal_driving published to the node (until the last slot)
START = 9.0  # s, start of the first fault


def _plant_drive(scenario, start, end):
    """Return the input events from ``start`` to ``end`` [s] (stamps from T0) and the truth."""
    sim = simulation(scenario, "paper_loaded")
    samples = [(T0 + t, n, v) for t, n, v in events(sim) if start <= t < end]
    return samples, {**sim.truth, "t": np.asarray(sim.truth["t"]) + T0}


def _clean(samples):
    core = RollPipeline(PRESETS["paper_loaded"])
    return [s for t, n, v in samples if (s := feed(core, t, n, v)) is not None]


def _publish(h, samples):
    expected = len(h.out["prediction"]) + sum(n == "imu" for _, n, _ in samples)
    for t, name, value in samples:
        if name == "steering":
            h.steering(t, value)
        elif name == "speed":
            h.speed(t, value)
        else:
            h.imu(t, *value)
    h.spin_until(lambda: len(h.out["prediction"]) == expected, what="all outputs")


def _node_steps(h):
    """Step-like records (t, active, state: r and body roll phi, ltr, warning_level)."""
    phi = {(roll := cv.parse_roll(m))["stamp"]: roll["roll"] for m in h.out["roll"]}
    states = {cv.stamp_seconds(m.header.stamp): cv.state_from_message(m)
              for m in h.out["state"]}
    steps = []
    for msg in h.out["prediction"]:
        p = cv.parse_prediction(msg)
        r = states.get(p["stamp"], {}).get("r", math.nan)
        state = np.array([0.0, r, 0.0, phi.get(p["stamp"], math.nan)])
        steps.append(SimpleNamespace(t=p["stamp"], active=p["active"] == 1.0, state=state,
                                     ltr=p["ltr"], warning_level=int(p["warning_level"])))
    return steps


#: Issue 15's fault classes (and one in-range one the guard catches; the others are tested on
#: the core, test_faults.py), published one after another into one drive of the node: each
#: starts SLACK [s] after the previous one ended (its recovery is measured up to the next).
#: Steering of ±3 rad for 2 s has a test of its own, in a fishhook.
SEQUENCE = [f for f in faults.FAULTS if "in range" not in f.name and "±3" not in f.name] + [
    f for f in faults.FAULTS if f.name == "in range: roll rate 1.5 rad/s, 1 s"]
SLACK = 2.2


def _slots():
    """(fault, start [s] in normal_driving) of :data:`SEQUENCE`."""
    slots, start = [], START
    for fault in SEQUENCE:
        slots.append((fault, start))
        start += fault.duration + SLACK
    return slots


def _what_the_node_did(fault):
    """(input, drop counter, count) the fault leaves in the node's input health."""
    samples = round(fault.duration * 100) + 1  # 100 Hz IMU, 50 Hz steering; both ends
    if fault.input == "steering":
        return "steering", "out-of-range", 1 if fault.duration == 0 else samples // 2
    if "in range" in fault.name:
        return "imu", "inconsistent channel", None  # the guard's re-admissions undone
    if fault.name.startswith("NaN"):
        return "imu", None, 0  # unused axes: nothing dropped
    channel = {"gyro_z": "yaw_rate", "gyro_x": "roll_rate", "acc_y": "lateral_accel"}
    return "imu", f"out-of-range {channel[fault.fields[0]]}", samples


def test_every_fault_class_recovers_within_2_s_through_the_node(make_harness):  # noqa: F811 (fixture)
    """The fault classes of issue 15 through the real node, one drive, one after another."""
    slots = _slots()
    end = slots[-1][1] + slots[-1][0].duration + SLACK
    samples, truth = _plant_drive("normal_driving", WINDOW[0], end)
    clean = _clean(samples)
    faulted = samples
    for fault, start in slots:
        faulted = list(faults.inject(faulted, fault, T0 + start))
    h = make_harness(steering="joint_state", speed="twist_stamped")
    health = h.node.pipeline.inputs.health
    for i, (fault, start) in enumerate(slots):
        until = T0 + (slots[i + 1][1] if i + 1 < len(slots) else end)
        before = {name: dict(health[name].dropped) for name in health}
        _publish(h, [e for e in faulted if (i == 0 or e[0] >= T0 + start) and e[0] < until])
        name, key, count = _what_the_node_did(fault)
        dropped = {k: v - before[name].get(k, 0) for k, v in health[name].dropped.items()}
        if key is None:
            assert not any(dropped.values()), (fault.name, dropped)
        elif count is None:
            assert dropped.get(key, 0) > 0, (fault.name, dropped)
        else:
            assert dropped.get(key, 0) == count, (fault.name, dropped)
        result = faults.recovery([s for s in clean if s.t < until],
                                 [s for s in _node_steps(h) if s.t < until], T0 + start,
                                 T0 + start + fault.duration, truth)
        assert result.recovery_time <= 2.0, (fault.name, result)
        assert result.outputs_lost == 0, (fault.name, result)
    assert not h.node.errors


def test_a_steering_outage_in_a_fishhook_recovers_through_the_node(make_harness):  # noqa: F811 (fixture)
    """±3 rad for 2 s from 3 s, mid-fishhook: the filter rides the outage out."""
    fault = next(f for f in faults.FAULTS if f.name == "steering ±3 rad, 2 s")
    samples, truth = _plant_drive("fishhook", 0.0, math.inf)
    h = make_harness(steering="joint_state", speed="twist_stamped")
    _publish(h, list(faults.inject(samples, fault, T0 + 3.0)))
    result = faults.recovery(_clean(samples), _node_steps(h), T0 + 3.0, T0 + 5.0, truth)
    assert result.recovery_time <= 2.0, result
    assert not h.node.errors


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
    assert p.inputs.config.backward_jump == 5.0 and p.warning.backward_jump == 5.0
    assert not h.node.has_parameter("warning.backward_jump")
    assert h.node.set_parameters([Parameter("backward_jump", value=2.0)])[0].successful
    assert p.inputs.config.backward_jump == 2.0 and p.warning.backward_jump == 2.0


def test_filter_rate_and_missing_samples_at_1khz(make_harness):  # noqa: F811 (fixture)
    h = make_harness(sim_time=True, diagnostics_period=60.0, **{"filter.rate": 100.0})
    h.set_clock(T0)
    n_out = len(h.out["prediction"])
    feed_1khz(h, 400, lost=(7,))  # lost samples: 10 %
    h.spin_until(lambda: len(h.out["prediction"]) >= n_out + 38, what="averaged steps")
    assert len(h.out["prediction"]) - n_out <= 41  # one step per 10 ms, not per sample
    d = h.diagnostics()
    values = {kv.key: kv.value for kv in d["imu input"].values}
    assert float(values["observed rate [Hz]"]) == pytest.approx(1000.0, rel=0.05)
    assert int(values["missing (stamp gaps)"]) >= 38
    assert _level(d["imu input"]) == "WARN" and "missing" in d["imu input"].message
    assert not h.node.errors and not sum(h.node.pipeline.inputs.health["imu"].dropped.values())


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
