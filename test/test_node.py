"""The ROS 2 node with real publishers and subscriptions, in-process executor, no launch.

Every exchange is waited for (bounded loops), so the order in which the node sees samples is the
order they were published and the node can be compared sample by sample with the core
:class:`RollPipeline` fed the same samples directly.
"""

import functools
import math
import time
from collections import Counter

import numpy as np
import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import AccelWithCovarianceStamped, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray, UInt8  # noqa: E402

from roll_predictor import params  # noqa: E402
from roll_predictor.ros import conversions as cv  # noqa: E402
from roll_predictor.ros.node import RollPredictorNode  # noqa: E402

TIMEOUT = 20.0  # generous: the machine is shared
T0 = 1000.0  # stamps start here (a zero stamp means "unset")
JOINT = "front_steer"
QOS = QoSProfile(depth=1000)


class Harness:
    """The node under test plus an I/O node with publishers and subscriptions."""

    def __init__(self, context, steering="joint_state", speed="twist_stamped", sim_time=False,
                 **overrides):
        values = {"steering.type": steering, "speed.type": speed,
                  "steering.joint_name": JOINT, **overrides}
        self.overrides = values
        plist = [Parameter(k, value=v) for k, v in values.items()]
        if sim_time:
            plist.append(Parameter("use_sim_time", value=True))
        self.node = RollPredictorNode(context=context, parameter_overrides=plist)
        self.io = Node("roll_predictor_test_io", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.io)
        self.steering_type, self.speed_type = steering, speed
        self.imu_pub = self.io.create_publisher(Imu, "imu/data", QOS)
        self.steer_pub = self.io.create_publisher(
            Float64 if steering == "float64" else JointState, "vehicle/steering_angle", QOS)
        self.speed_pub = self.io.create_publisher(
            {"float64": Float64, "odometry": Odometry, "twist_stamped": TwistStamped}[speed],
            "vehicle/speed", QOS)
        self.clock_pub = self.io.create_publisher(Clock, "/clock", QOS)
        self.out = {name: [] for name in ("state", "accel", "roll", "prediction", "warning",
                                          "diag")}
        for name, kind, topic in (
                ("state", Odometry, "/roll_predictor/state"),
                ("accel", AccelWithCovarianceStamped, "/roll_predictor/lateral_acceleration"),
                ("roll", Float64MultiArray, "/roll_predictor/roll"),
                ("prediction", Float64MultiArray, "/roll_predictor/prediction"),
                ("warning", UInt8, "/roll_predictor/warning_level"),
                ("diag", DiagnosticArray, "/diagnostics")):
            self.io.create_subscription(kind, topic, self.out[name].append, QOS)
        pubs = [self.imu_pub, self.steer_pub, self.speed_pub]
        if sim_time:
            pubs.append(self.clock_pub)
        node_pubs = [self.node.state_pub, self.node.accel_pub, self.node.roll_pub,
                     self.node.prediction_pub,
                     self.node.warning_pub, self.node.diagnostics_pub]
        self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs + node_pubs),
                        what="discovery")

    def close(self):
        self.executor.remove_node(self.node)
        self.executor.remove_node(self.io)
        self.executor.shutdown()
        self.node.destroy_node()
        self.io.destroy_node()

    # ---------------------------------------------------------------- waiting
    def spin_until(self, condition, timeout=TIMEOUT, what="condition"):
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}")
            self.executor.spin_once(timeout_sec=0.01)

    def received(self, name):
        return (self.node.pipeline.inputs.health[name].received + self.node.errors[name]
                + sum(self.node.node_drops[name].values()))

    def _send(self, name, pub, msg):
        before = self.received(name)
        pub.publish(msg)
        self.spin_until(lambda: self.received(name) > before, what=f"{name} message")

    # ---------------------------------------------------------------- inputs
    def set_clock(self, t):
        stamp = cv.seconds_stamp(t)
        self.clock_pub.publish(Clock(clock=stamp))
        target = stamp.sec * 10**9 + stamp.nanosec
        self.spin_until(lambda: self.node.get_clock().now().nanoseconds == target,
                        what=f"clock {t}")

    def steering(self, t, value, joint=JOINT):
        if self.steering_type == "float64":
            msg = Float64(data=float(value))
        else:
            msg = JointState(name=["wheel", joint], position=[0.0, float(value)])
            msg.header.stamp = cv.seconds_stamp(t)
        self._send("steering", self.steer_pub, msg)

    def speed(self, t, value):
        if self.speed_type == "float64":
            msg = Float64(data=float(value))
        elif self.speed_type == "odometry":
            msg = Odometry()
            msg.header.stamp = cv.seconds_stamp(t)
            msg.twist.twist.linear.x = float(value)
        else:
            msg = TwistStamped()
            msg.header.stamp = cv.seconds_stamp(t)
            msg.twist.linear.x = float(value)
        self._send("speed", self.speed_pub, msg)

    def imu(self, t, omega, acc, cov=None, expect_output=True):
        msg = imu_message(t, omega, acc, cov)
        before = len(self.out["prediction"])
        self._send("imu", self.imu_pub, msg)
        if expect_output:
            self.spin_until(lambda: len(self.out["prediction"]) > before, what="prediction")
        return msg

    def diagnostics(self):
        before = len(self.out["diag"])
        self.node.publish_diagnostics()
        self.spin_until(lambda: len(self.out["diag"]) > before, what="diagnostics")
        return {s.name.split(": ")[1]: s for s in self.out["diag"][-1].status}


def imu_message(t, omega, acc, cov=None):
    msg = Imu()
    msg.header.stamp = cv.seconds_stamp(t)
    msg.header.frame_id = "imu_link"
    (msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z) = omega
    (msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z) = acc
    if cov is not None:
        msg.angular_velocity_covariance = cov[0]
        msg.linear_acceleration_covariance = cov[1]
    return msg


@pytest.fixture
def make_harness(ros_context):
    made = []

    def make(**kwargs):
        h = Harness(ros_context, **kwargs)
        made.append(h)
        return h
    yield make
    for h in made:
        h.close()


# ------------------------------------------------------------------------ plant data
@functools.lru_cache(maxsize=1)
def _lane_change():
    """Simulate the loaded truck's 80 km/h lane change (once for the module)."""
    from plant_runs import simulation

    return simulation("lane_change_80", "paper_loaded")


def plant_events(n_imu=None, steer_scale=1.0, steer_offset=0.0):
    """Plant samples (lane change at 80 km/h, loaded truck) as time-ordered events."""
    sim = _lane_change()
    imu, steer, speed = sim.imu, sim.steering, sim.speed_sensor
    n = len(imu["t"]) if n_imu is None else n_imu
    t_end = imu["t"][n - 1]
    events = [(t, 0, "steering", steer_scale * a + steer_offset)
              for t, a in zip(steer["t"], steer["angle"]) if t <= t_end]
    events += [(t, 1, "speed", v) for t, v in zip(speed["t"], speed["speed"]) if t <= t_end]
    events += [(imu["t"][i], 2, "imu", ((imu["gyro_x"][i], imu["gyro_y"][i], imu["gyro_z"][i]),
                                        (imu["acc_x"][i], imu["acc_y"][i], imu["acc_z"][i])))
               for i in range(n)]
    return [(T0 + t, k, kind, v) for t, k, kind, v in sorted(events, key=lambda e: e[:2])]


def run_against_core(h, events, sim_time=False, cov=None, every_imu=True):
    """Publish events to the node and feed the core; return the core's results.

    ``every_imu`` False: an IMU message may give no step (input delays), and the steps
    there are are returned.
    """
    core = params.configs_from_parameters(h.overrides).pipeline()
    results = []
    for t, _, kind, value in events:
        if sim_time:
            h.set_clock(t)
        t_msg = cv.stamp_seconds(cv.seconds_stamp(t))
        if kind == "steering":
            h.steering(t, value)
            core.on_steering(t_msg, value)
        elif kind == "speed":
            h.speed(t, value)
            core.on_speed(t_msg, value)
        else:
            msg = h.imu(t, *value, cov=cov, expect_output=every_imu)
            omega, acc = cv.imu_vectors(msg)
            results.append(core.on_imu(t_msg, omega, acc, cv.imu_std(msg, np.eye(3))))
    return results if every_imu else [r for r in results if r is not None]


def assert_same(h, results):
    assert all(r is not None for r in results)
    n_active = sum(r.active for r in results)
    h.spin_until(lambda: len(h.out["warning"]) == len(results)
                 and len(h.out["state"]) == len(h.out["accel"]) == len(h.out["roll"])
                 == n_active, what="the last outputs")
    assert len(h.out["prediction"]) == len(results)
    active = [r for r in results if r.active]
    assert len(active) > 0.8 * len(results), "the estimate should be active most of the time"
    for msg, r in zip(h.out["prediction"], results):
        np.testing.assert_allclose(msg.data, cv.prediction_values(r), rtol=1e-12, atol=1e-15)
    assert len(h.out["state"]) == len(h.out["accel"]) == len(active)
    for msg, r in zip(h.out["state"], active):
        got = cv.state_from_message(msg)
        np.testing.assert_allclose([got[k] for k in ("beta", "r", "phi_dot")], r.state[:3],
                                   rtol=1e-9, atol=1e-12)
        # The orientation is the gravity-referenced roll (body roll plus bank, as an INS).
        assert got["roll_gravity"] == pytest.approx(r.state[3] + r.bank, rel=1e-9, abs=1e-12)
        assert cv.stamp_seconds(msg.header.stamp) == pytest.approx(r.t, abs=1e-9)
        assert msg.child_frame_id == "base_link" and msg.header.frame_id == "odom"
    for msg, r in zip(h.out["accel"], active):
        assert msg.accel.accel.linear.y == r.ay
    for msg, r in zip(h.out["roll"], active):
        assert msg.layout.dim[0].label == cv.ROLL_LABEL
        got = cv.parse_roll(msg)
        assert got["stamp"] == r.t and got["roll"] == r.state[3] and got["bank"] == r.bank
        assert got["roll_gravity"] == r.roll_gravity
        assert got["roll_variance"] == r.covariance[3, 3] and got["bank_variance"] == r.bank_var
        assert got["roll_gravity_variance"] == r.roll_gravity_var > 0.0
    assert [m.data for m in h.out["warning"]] == [r.published_level for r in results]


# ------------------------------------------------------------------------ tests
def test_plant_messages_give_the_core_estimates(make_harness):
    """The whole lane change, JointState steering and TwistStamped speed."""
    h = make_harness(steering="joint_state", speed="twist_stamped")
    results = run_against_core(h, plant_events())
    assert_same(h, results)
    assert max(abs(r.ltr) for r in results if r.active) > 0.2  # a real manoeuvre


def test_odometry_speed_steering_wheel_ratio_and_imu_covariance(make_harness):
    """Steering-wheel angle (ratio 20, offset), Odometry speed, covariances in the Imu."""
    h = make_harness(steering="joint_state", speed="odometry",
                     **{"steering.ratio": 20.0, "steering.offset": 0.05})
    cov = (np.diag([4e-6, 4e-6, 1e-5]).ravel().tolist(),
           np.diag([0.01, 0.0225, 0.01]).ravel().tolist())
    results = run_against_core(h, plant_events(n_imu=150, steer_scale=20.0, steer_offset=0.05),
                               cov=cov)
    assert_same(h, results)
    assert h.node.pipeline.inputs.config.steering_ratio == 20.0


def test_load_estimation_publishes_roll_moment_arm(make_harness):
    """load_estimation.enabled: ~/roll_moment_arm per step, equal to the core's; diagnostics."""
    h = make_harness(**{"load_estimation.enabled": True, "load_estimation.min_speed": 4.0})
    assert h.node.pipeline.load is not None
    arms = []
    h.io.create_subscription(Float64MultiArray, "/roll_predictor/roll_moment_arm", arms.append,
                             QOS)
    h.spin_until(lambda: h.node.roll_moment_arm_pub.get_subscription_count() > 0,
                 what="discovery")
    results = run_against_core(h, plant_events(n_imu=200))
    assert_same(h, results)
    h.spin_until(lambda: len(arms) == len(results), what="~/roll_moment_arm")
    assert arms[0].layout.dim[0].label == ("stamp,roll_moment_arm,roll_moment_arm_std,"
                                           "load_fraction,load_fraction_std")
    for msg, r in zip(arms, results):
        np.testing.assert_allclose(msg.data, cv.roll_moment_arm_values(r), rtol=1e-12)
    last = cv.parse_roll_moment_arm(arms[-1])
    assert 0.3 <= last["roll_moment_arm"] <= 1.2 and last["roll_moment_arm_std"] > 0.0
    assert np.isnan(last["load_fraction"]) and np.isnan(last["load_fraction_std"])  # no load cases
    values = {kv.key: kv.value for kv in h.diagnostics()["load estimation"].values}
    assert values["enabled"] == "true" and "excited" in values and "updates" in values
    status = h.diagnostics()["load estimation"]
    why = {kv.key: kv.value for kv in status.values}.get("holding because", "")
    assert status.message.startswith("learning" if not why else f"holding ({why})")
    assert float(values["roll_moment_arm [m]"]) == pytest.approx(last["roll_moment_arm"])
    # Run-time fields are applied; structural ones are read-only.
    assert h.node.set_parameters([Parameter("load_estimation.min_speed", value=6.0)])[0].successful
    assert h.node.pipeline.load.config.min_speed == 6.0
    assert not h.node.set_parameters([Parameter("load_estimation.enabled",
                                                value=False)])[0].successful


def test_without_a_roll_gyro_nothing_is_learned_and_diagnostics_say_why(make_harness):
    h = make_harness(**{"imu.mounting": "chassis", "imu.use_roll_rate": False})
    assert h.node.pipeline.load is None and h.node.roll_moment_arm_pub is None
    status = h.diagnostics()["load estimation"]
    assert status.level == DiagnosticStatus.OK and "needs the roll-rate gyro" in status.message
    values = {kv.key: kv.value for kv in status.values}
    assert values["enabled"] == "false"


def test_float64_inputs_are_stamped_with_sim_time(make_harness):
    """Default Float64 inputs: stamped with the node clock, here /clock (use_sim_time)."""
    h = make_harness(steering="float64", speed="float64", sim_time=True)
    results = run_against_core(h, plant_events(n_imu=100), sim_time=True)
    assert_same(h, results)
    health = h.node.pipeline.inputs.health
    assert health["steering"].last_stamp == pytest.approx(plant_events(n_imu=100)[-1][0] - 0.002,
                                                          abs=0.02)
    assert sum(health["speed"].dropped.values()) == 0


def test_parameters_rejected_and_changed_at_run_time(make_harness):
    h = make_harness()
    node = h.node
    bad = {
        "vehicle.mass": (1.0, "vehicle.mass"),
        "vehicle.sprung_mass": (1e5, "vehicle.sprung_mass"),
        "filter.lateral_accel_std": (0.0, "filter.lateral_accel_std"),
        "prediction.friction": ("magic", "prediction.friction"),
        "imu.rotation": ([0.0, 4.0, 0.0], "imu.rotation"),
        "warning.critical_time": (5.0, "warning.critical_time"),
        "imu.mounting": ("chassis", "read-only"),
        "speed.type": ("odometry", "read-only"),
    }
    for name, (value, text) in bad.items():
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful, name
        assert text in result.reason, result.reason
    assert node.get_parameter("vehicle.mass").value == 7660.0
    # Run-time changes reach the pipeline without a restart.
    ok = [Parameter("warning.caution_time", value=2.5),
          Parameter("filter.lateral_accel_std", value=0.2),
          Parameter("prediction.horizon", value=2.0),
          Parameter("vehicle.roll_moment_arm", value=0.8),
          Parameter("steering.offset", value=0.01),
          Parameter("frame_id", value="chassis_link"),
          Parameter("diagnostics_period", value=0.5)]
    assert all(r.successful for r in node.set_parameters(ok))
    p = node.pipeline
    assert p.warning.config.caution_time == 2.5
    assert p.estimator.config.noise.lateral_accel_std == 0.2
    assert p.predictor.config.horizon == 2.0
    assert p.vehicle.roll_moment_arm == 0.8 and p.predictor.vehicle.roll_moment_arm == 0.8
    assert p.inputs.config.steering_offset == 0.01 and node.frame_id == "chassis_link"
    assert node._diag_timer.timer_period_ns == 500_000_000
    d = node.describe_parameter("vehicle.mass")
    assert d.floating_point_range[0].from_value == 100.0 and "kg" in d.description
    assert node.describe_parameter("imu.mounting").read_only


def test_parameter_service_rejects_with_a_message(make_harness):
    from rclpy.parameter_client import AsyncParameterClient

    h = make_harness()
    client = AsyncParameterClient(h.io, "roll_predictor")
    h.spin_until(lambda: client.services_are_ready(), what="parameter services")
    future = client.set_parameters([Parameter("filter.min_speed", value=100.0)])
    h.spin_until(future.done, what="set_parameters")
    result = future.result().results[0]
    assert not result.successful and "filter.min_speed" in result.reason
    future = client.set_parameters([Parameter("filter.min_speed", value=5.0)])
    h.spin_until(future.done, what="set_parameters")
    assert future.result().results[0].successful
    assert h.node.pipeline.estimator.config.min_speed == 5.0


def test_bad_parameters_at_start_fail_with_a_clear_message(ros_context):
    with pytest.raises(ValueError, match="vehicle.sprung_mass"):
        RollPredictorNode(context=ros_context,
                          parameter_overrides=[Parameter("vehicle.sprung_mass", value=9000.0)])


STRAIGHT = ((0.0, 0.0, 0.0), (0.0, 0.0, 9.81))


def feed_1khz(h, n, lost=()):
    """Publish a 1 kHz IMU from ``T0`` for ``n`` samples, steering and speed at 100 Hz.

    Samples whose index modulo 10 is in ``lost`` are skipped; the sim clock follows at 100 Hz;
    no output is expected per sample.
    """
    for i in range(n):
        if i % 10 in lost:
            continue
        t = T0 + 0.001 * i
        if i % 10 == 0:
            h.set_clock(t)
            h.steering(t, 0.0)
            h.speed(t, 20.0)
        h.imu(t, *STRAIGHT, expect_output=False)


def _drive(h, t0, n, dt=0.01, steering=True, speed=20.0, clock=True, every=1,
           expect_output=True):
    """Straight driving: IMU at 1/dt, steering and speed every ``every`` IMU samples."""
    t = t0
    for i in range(n):
        t = t0 + i * dt
        if clock:
            h.clock_pub.publish(Clock(clock=cv.seconds_stamp(t)))
        if i % every == 0:
            if steering:
                h.steering(t, 0.0)
            if speed is not None:
                h.speed(t, speed)
        h.imu(t, *STRAIGHT, expect_output=expect_output)
    return t


def _assert_all_ok(d):
    """Every /diagnostics status of the node is OK."""
    assert {k: _level(s) for k, s in d.items()} == {
        "imu input": "OK", "steering input": "OK", "speed input": "OK", "filter": "OK",
        "load estimation": "OK"}, {k: s.message for k, s in d.items()}


def _level(status):
    return {DiagnosticStatus.OK: "OK", DiagnosticStatus.WARN: "WARN",
            DiagnosticStatus.ERROR: "ERROR", DiagnosticStatus.STALE: "STALE"}[status.level]


def test_bad_inputs_give_diagnostics_and_the_estimate_recovers(make_harness):
    h = make_harness(sim_time=True, diagnostics_period=60.0)
    p = h.node.pipeline
    h.set_clock(T0)
    # Missing speed: inactive, speed STALE.
    _drive(h, T0, 5, speed=None)
    d = h.diagnostics()
    assert _level(d["speed input"]) == "STALE" and "no message" in d["speed input"].message
    assert not h.out["state"] and "speed" in p.inactive_reason
    # Good data: everything OK.
    t = _drive(h, T0 + 0.05, 100)
    h.set_clock(t)
    d = h.diagnostics()
    _assert_all_ok(d)
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0
    # NaN / inf fields: dropped and counted, no crash.
    t += 0.01
    h.steering(t, math.inf)
    h.speed(t, math.nan)
    h.imu(t, (0.0, 0.0, math.nan), (0.0, math.nan, 9.81))
    h.imu(t + 0.01, *STRAIGHT, cov=([math.nan] * 9, [-1.0] + [0.0] * 8))
    # A JointState without the configured joint.
    h.steering(t, 0.0, joint="other")
    d = h.diagnostics()
    assert _level(d["steering input"]) == "WARN" and "missing" in d["steering input"].message
    assert _level(d["speed input"]) == "WARN" and "non-finite" in d["speed input"].message
    assert _level(d["imu input"]) == "WARN" and "non-finite" in d["imu input"].message
    # Stamps going backwards and duplicates: dropped, no output.
    t += 0.02
    h.imu(t, *STRAIGHT)
    n_out = len(h.out["prediction"])
    h.imu(t - 0.005, *STRAIGHT, expect_output=False)
    h.imu(t, *STRAIGHT, expect_output=False)
    assert len(h.out["prediction"]) == n_out
    dropped = p.inputs.health["imu"].dropped
    assert dropped["out-of-order"] == 1 and dropped["duplicate"]
    d = h.diagnostics()
    assert "out-of-order" in d["imu input"].message and "duplicate" in d["imu input"].message
    # A bag loop: the clock jumps back, the filter resets and recovers.
    h.set_clock(T0)
    assert p.resets["clock jump backwards"] == 1
    _drive(h, T0, 30)
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0
    d = h.diagnostics()
    assert _level(d["filter"]) == "WARN" and "reset" in d["filter"].message
    # Stale steering: inactive, steering STALE; back when it returns.
    t = _drive(h, T0 + 0.3, 80, steering=False)
    h.set_clock(t)
    d = h.diagnostics()
    assert _level(d["steering input"]) == "STALE"
    assert _level(d["filter"]) == "WARN" and "steering" in d["filter"].message
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 0.0
    t = _drive(h, t + 0.01, 5)
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0
    # Speed 0: inactive for a normal reason (OK), then re-entry.
    t = _drive(h, t + 0.01, 20, speed=0.0)
    h.set_clock(t)
    d = h.diagnostics()
    assert _level(d["filter"]) == "OK" and "speed below minimum" in d["filter"].message
    t = _drive(h, t + 0.01, 20)
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0
    # A burst at 10x the rate (1 kHz): every sample taken, none dropped, averaged to 200 Hz.
    dropped = sum(p.inputs.health["imu"].dropped.values())
    n_out = len(h.out["prediction"])
    t = _drive(h, t + 0.001, 200, dt=0.001, every=10, expect_output=False)
    h.spin_until(lambda: len(h.out["prediction"]) >= n_out + 39, what="averaged steps")
    assert len(h.out["prediction"]) <= n_out + 41
    assert sum(p.inputs.health["imu"].dropped.values()) == dropped
    # A forward gap beyond max_gap re-initialises rather than propagating blindly.
    t = _drive(h, t + 1.0, 5)
    assert p.resets["gap"] == 1
    assert cv.parse_prediction(h.out["prediction"][-1])["active"] == 1.0
    # An unset (zero) IMU stamp falls back to the node clock.
    t += 0.01
    h.set_clock(t)
    h.steering(t, 0.0)
    h.speed(t, 20.0)
    h.imu(0.0, *STRAIGHT)
    assert cv.parse_prediction(h.out["prediction"][-1])["stamp"] == pytest.approx(t)
    # An exception inside the core: caught, counted, ERROR; the node goes on.
    original = p.estimate
    p.estimate = lambda *a, **k: 1 / 0
    h.imu(t + 0.01, *STRAIGHT, expect_output=False)
    p.estimate = original
    h.set_clock(t + 0.01)
    d = h.diagnostics()
    assert _level(d["filter"]) == "ERROR" and h.node.errors == Counter(imu=1)
    # Recovered: good data gives an active estimate and all-OK diagnostics.
    t = _drive(h, t + 0.02, 100)
    h.set_clock(t)
    d = h.diagnostics()
    _assert_all_ok(d)
    state = cv.state_from_message(h.out["state"][-1])
    assert abs(state["roll_gravity"]) < 0.01 and abs(state["r"]) < 0.01
    values = {kv.key: kv.value for kv in d["imu input"].values}
    assert float(values["rate [Hz]"]) == pytest.approx(100.0, rel=0.05)


def test_diagnostics_timer_runs_on_ros_time(make_harness):
    h = make_harness(sim_time=True, diagnostics_period=0.5)
    assert h.node.roll_moment_arm_pub is not None  # learning is on by default
    h.set_clock(T0)
    for k in range(1, 5):  # sim time advances: the timer fires, no wall-clock dependence
        h.clock_pub.publish(Clock(clock=cv.seconds_stamp(T0 + 0.5 * k)))
        h.spin_until(lambda: len(h.out["diag"]) >= k, what="periodic diagnostics")
    names = {s.name for s in h.out["diag"][-1].status}
    assert names == {"/roll_predictor: imu input", "/roll_predictor: steering input",
                     "/roll_predictor: speed input", "/roll_predictor: filter",
                     "/roll_predictor: load estimation"}
    assert cv.stamp_seconds(h.out["diag"][-1].header.stamp) >= T0 + 0.5


def test_input_delays_publish_the_moment_each_step_describes(make_harness):
    """With steering.delay / speed.delay the node runs the largest delay behind the IMU."""
    h = make_harness(**{"steering.delay": 0.05, "speed.delay": 0.1})
    events = plant_events(n_imu=150)
    results = run_against_core(h, events, every_imu=False)
    # 0.1 s at 100 Hz: the first ten IMU messages only fill the delay line, and each one after
    # gives the step of the IMU sample ten before it
    imu_stamps = [cv.stamp_seconds(cv.seconds_stamp(t)) for t, _, kind, _ in events
                  if kind == "imu"]
    assert [r.t for r in results] == imu_stamps[:150 - 10]
    assert_same(h, results)
    for msg, r in zip(h.out["state"], [r for r in results if r.active]):
        assert cv.stamp_seconds(msg.header.stamp) == pytest.approx(r.t, abs=1e-9)
