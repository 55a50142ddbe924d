"""What the node says when it does not know, and what it never loses silently (real rclpy).

``~/warning_level`` is 3 (unavailable) whenever the estimate is blind, with the reason on
``/diagnostics``; negative speed is named; a 1 kHz IMU at the default ``filter.rate`` 0 is
averaged by the node itself; ``/diagnostics`` goes on through repeated ``diagnostics_period``
sets; resets and drops reach the node log.
"""

import pytest

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from test_node import STRAIGHT, T0, _drive, _level, feed_1khz, make_harness  # noqa: E402,F401

from roll_predictor.inputs import AUTO_RATE  # noqa: E402
from roll_predictor.prediction.warning import UNAVAILABLE  # noqa: E402
from roll_predictor.ros import conversions as cv  # noqa: E402


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _last(h):
    return h.out["warning"][-1].data, cv.parse_prediction(h.out["prediction"][-1])


def test_blind_is_unavailable_never_none(make_harness):  # noqa: F811 (fixture)
    """Steering missing, speed negative: level 3 and the reason named.

    IMU stamps 2 s behind the node clock: the IMU input WARN (not STALE: it arrives) and the
    filter WARN naming the lateness, never active and OK.
    """
    h = make_harness(sim_time=True, diagnostics_period=60.0)
    h.set_clock(T0)
    _drive(h, T0, 3, steering=False)  # no steering yet
    level, pred = _last(h)
    assert level == UNAVAILABLE and pred["warning_level"] == UNAVAILABLE and not pred["active"]
    d = h.diagnostics()
    assert "unavailable" in d["filter"].message and "steering" in d["filter"].message
    assert _values(d["filter"])["warning level"] == "unavailable"
    t = _drive(h, T0 + 0.03, 100)
    assert _last(h)[0] == 0 and _last(h)[1]["active"] == 1.0
    t = _drive(h, t + 0.01, 60, speed=-20.0)  # backward: dropped and named
    assert _last(h)[0] == UNAVAILABLE
    d = h.diagnostics()
    assert h.node.pipeline.inputs.health["speed"].dropped["backward"] == 60
    assert "backward speed -20 m/s" in d["speed input"].message
    assert "backward speed" in d["filter"].message and _level(d["filter"]) == "WARN"
    t = _drive(h, t + 0.01, 100)
    assert _last(h)[0] == 0
    h.set_clock(t + 2.0)  # the node clock 2 s ahead of the IMU stamps
    for i in range(5):
        h.steering(t + 0.01 * (i + 1), 0.0)
        h.speed(t + 0.01 * (i + 1), 20.0)
        h.imu(t + 0.01 * (i + 1), *STRAIGHT)
    d = h.diagnostics()
    assert _level(d["imu input"]) == "WARN" and "1.95 s behind the node" in d["imu input"].message
    assert _level(d["filter"]) == "WARN" and "1.95 s behind the node" in d["filter"].message
    assert _values(d["imu input"])["stamp behind node clock [s]"] == "1.95"


def test_a_1khz_imu_at_filter_rate_0_is_averaged_by_the_node(make_harness):  # noqa: F811
    h = make_harness(sim_time=True, diagnostics_period=60.0)
    h.set_clock(T0)
    n_out = len(h.out["prediction"])
    feed_1khz(h, 400)
    h.spin_until(lambda: len(h.out["prediction"]) >= n_out + 78, what="averaged steps")
    assert len(h.out["prediction"]) - n_out <= 82  # 200 Hz, not one step per sample
    assert h.node.pipeline.inputs.step_rate == AUTO_RATE
    d = h.diagnostics()
    assert "decimating" in d["filter"].message and "200 Hz" in d["filter"].message
    assert _values(d["filter"])["filter rate [Hz]"] == "200"
    imu = _values(d["imu input"])
    assert int(imu["received"]) == 400 and int(imu["missing (stamp gaps)"]) == 0


def test_diagnostics_go_on_through_repeated_period_changes(make_harness):  # noqa: F811
    """Set every 0.2 s (sim time), alternately 0.5 and 0.6 s: reports keep coming."""
    h = make_harness(sim_time=True, diagnostics_period=0.5)
    h.set_clock(T0)
    before = len(h.out["diag"])
    for k in range(1, 31):
        if k % 2 == 0:
            period = 0.5 if k % 4 else 0.6
            assert h.node.set_parameters([Parameter("diagnostics_period", value=period)]
                                         )[0].successful
        h.clock_pub.publish(Clock(clock=cv.seconds_stamp(T0 + 0.1 * k)))
        h.spin_until(lambda k=k: h.node.get_clock().now().nanoseconds
                     == round((T0 + 0.1 * k) * 1e9), what="clock")
    h.spin_until(lambda: len(h.out["diag"]) - before >= 4, what="diagnostics in 3 s")


def test_resets_and_range_drops_reach_the_node_log(make_harness):  # noqa: F811 (fixture)
    h = make_harness(sim_time=True, diagnostics_period=60.0)
    logged = []
    h.node._warn = lambda key, text: logged.append(text)
    h.set_clock(T0)
    t = _drive(h, T0, 20)
    h.set_clock(t + 1.0)
    t = _drive(h, t + 1.0, 5)  # a 1 s IMU gap: a "gap" reset
    h.steering(t + 0.01, 0.0)
    h.speed(t + 0.01, 20.0)
    h.imu(t + 0.01, (0.0, 0.0, 0.0), (0.0, 100.0, 9.81))  # out of range: dropped channel
    assert any(text.startswith("filter reset: gap") for text in logged), logged
    assert any("lateral_accel 100 outside" in text for text in logged), logged
