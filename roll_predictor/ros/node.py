"""The ``roll_predictor`` ROS 2 node: sensor messages in, estimate, prediction and warning out.

A thin shell around :class:`roll_predictor.pipeline.RollPipeline`: callbacks convert messages
(:mod:`.conversions`), call the pipeline and publish; parameters come from the core table
(:mod:`.parameters`, :mod:`roll_predictor.params`); ``/diagnostics`` from the pipeline's health
(:mod:`.diagnostics`). Every callback catches, counts and logs (throttled) whatever goes wrong,
so no input can stop the node.

Time: header stamps of Imu, JointState, Odometry and TwistStamped (an unset, zero stamp falls
back to the node clock); Float64 inputs get the node clock's ``now()``, which is simulated time
under replay with ``use_sim_time``. The IMU drives the filter. A backward jump of the node clock
(a looping bag under sim time) resets the filter through a clock jump callback.
"""

from __future__ import annotations

import copy
import math
import signal
import sys
import time
from collections import Counter
from typing import Any, Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelWithCovarianceStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import ClockChange, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64, Float64MultiArray, UInt8

from ..configs import Configs
from ..estimation.estimate import Estimate
from ..inputs import INPUTS
from ..pipeline import StepResult
from . import conversions, startup
from .diagnostics import DiagnosticsReporter, FilterStats
from .parameters import ParameterHandler

NODE_NAME = "roll_predictor"
#: IMU messages handled per executor wake-up: the one delivered and those already queued
#: behind it (10 ms at 1 kHz, so steering and speed are never more than that behind).
IMU_BURST = 10

#: Topic names (relative inputs, private outputs).
IMU_TOPIC = "imu/data"
STEERING_TOPIC = "vehicle/steering_angle"
SPEED_TOPIC = "vehicle/speed"
STATE_TOPIC = "~/state"
ACCEL_TOPIC = "~/lateral_acceleration"
#: Body roll, road bank and gravity-referenced roll with variances, one per active step.
ROLL_TOPIC = "~/roll"
PREDICTION_TOPIC = "~/prediction"
WARNING_TOPIC = "~/warning_level"
#: Published only with ``load_estimation.enabled``, one message per filter step.
ROLL_MOMENT_ARM_TOPIC = "~/roll_moment_arm"
DIAGNOSTICS_TOPIC = "/diagnostics"

#: Output QoS: reliable, keep last 1000 (one second at 1 kHz: a subscriber that stalls for
#: less than that loses nothing).
OUTPUT_QOS = QoSProfile(depth=1000)

#: Input QoS: ``qos_profile_sensor_data`` (best effort, volatile, keep last) with a depth of
#: 1000 instead of 5, so that a scheduling hiccup at 1 kHz (Python's garbage collector, another
#: process) does not drop IMU samples.
SENSOR_QOS = copy.copy(qos_profile_sensor_data)
SENSOR_QOS.depth = 1000

#: Minimum interval [s] between two log lines of the same kind (log throttling only).
LOG_INTERVAL = 5.0

_STEERING_TYPES = {"float64": Float64, "joint_state": JointState}
_SPEED_TYPES = {"float64": Float64, "odometry": Odometry, "twist_stamped": TwistStamped}


class RollPredictorNode(Node):
    """Rollover prediction node (see the README's "ROS 2 node" section).

    Args:
        node_name: the node name (``roll_predictor``).
        **kwargs: passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``,
            ``cli_args``, ``namespace`` ...).
    """

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.node_drops: dict[str, Counter] = {name: Counter() for name in INPUTS}
        self.errors: Counter = Counter()
        self.stats = FilterStats()
        self._last_log: dict[str, float] = {}
        self._logged = (0, 0)  # filter resets and IMU drops already logged
        # The output messages by publisher, made by the first step and filled again for each next
        # one: publish() serialises a message before it returns, and making one (Odometry:
        # tens of microseconds) costs more than filling it.
        self._out: dict[Any, Any] = {}
        self._step_rate = 0.0  # filter steps per second last logged (0: every IMU sample)
        self._params = ParameterHandler(self, self._on_parameters)
        values = self._params.values
        self.pipeline = self._params.configs.pipeline()
        self._imu_std = conversions.ImuStd(self.pipeline.inputs.rotation)
        self.frame_id = str(values["frame_id"])
        self.joint_name = str(values["steering.joint_name"])
        self._create_publishers()
        self._create_subscriptions(str(values["steering.type"]), str(values["speed.type"]))
        name = self.get_fully_qualified_name()  # /truck1/roll_predictor: distinct per node
        self._diagnostics = DiagnosticsReporter(name, hardware_id=name)
        self._diag_timer = self.create_timer(float(values["diagnostics_period"]),
                                             self.publish_diagnostics)
        threshold = JumpThreshold(
            min_forward=None,
            min_backward=Duration(seconds=-self.pipeline.inputs.config.backward_jump),
            on_clock_change=True)
        self._jump_handle = self.get_clock().create_jump_callback(
            threshold, post_callback=self._on_clock_jump)
        self.get_logger().info(
            f"roll_predictor: vehicle_preset {values['vehicle_preset']}, imu.mounting "
            f"{values['imu.mounting']}, steering {values['steering.type']}, speed "
            f"{values['speed.type']}")
        if values["load_estimation.enabled"] and self.pipeline.load is None:
            self.get_logger().warning(f"load_estimation: {self.pipeline.adaptation.reason}")

    # ------------------------------------------------------------------ set-up
    def _create_publishers(self) -> None:
        self.state_pub = self.create_publisher(Odometry, STATE_TOPIC, OUTPUT_QOS)
        self.accel_pub = self.create_publisher(AccelWithCovarianceStamped, ACCEL_TOPIC,
                                               OUTPUT_QOS)
        self.roll_pub = self.create_publisher(Float64MultiArray, ROLL_TOPIC, OUTPUT_QOS)
        self.prediction_pub = self.create_publisher(Float64MultiArray, PREDICTION_TOPIC,
                                                    OUTPUT_QOS)
        self.warning_pub = self.create_publisher(UInt8, WARNING_TOPIC, OUTPUT_QOS)
        self.roll_moment_arm_pub = (
            self.create_publisher(Float64MultiArray, ROLL_MOMENT_ARM_TOPIC, OUTPUT_QOS)
            if self.pipeline.load is not None else None)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)

    def _create_subscriptions(self, steering_type: str, speed_type: str) -> None:
        qos = SENSOR_QOS
        self._imu_subscription = self.create_subscription(
            Imu, IMU_TOPIC, self._guard("imu", self._on_imu_burst), qos)
        steering_cb = (self._on_steering_float if steering_type == "float64"
                       else self._on_steering_joint)
        self.create_subscription(_STEERING_TYPES[steering_type], STEERING_TOPIC,
                                 self._guard("steering", steering_cb), qos)
        speed_cb = {"float64": self._on_speed_float, "odometry": self._on_speed_odometry,
                    "twist_stamped": self._on_speed_twist}[speed_type]
        self.create_subscription(_SPEED_TYPES[speed_type], SPEED_TOPIC,
                                 self._guard("speed", speed_cb), qos)

    # ------------------------------------------------------------------ robustness
    def _guard(self, name: str, callback: Callable[[Any], None]) -> Callable[[Any], None]:
        """Wrap a callback: any exception is counted, logged (throttled) and swallowed."""
        def guarded(msg: Any) -> None:
            try:
                callback(msg)
            except Exception as exc:  # noqa: BLE001 - never let bad input stop the node
                self.errors[name] += 1
                self._warn(f"error:{name}", f"{name} callback failed "
                           f"({self.errors[name]} so far): {type(exc).__name__}: {exc}")
        return guarded

    def _warn(self, key: str, text: str) -> None:
        """Log a warning at most once per :data:`LOG_INTERVAL` per ``key``."""
        now = time.monotonic()
        if now - self._last_log.get(key, -math.inf) >= LOG_INTERVAL:
            self._last_log[key] = now
            self.get_logger().warning(text)

    def _drop(self, name: str, reason: str) -> None:
        self.node_drops[name][reason] += 1
        self._warn(f"drop:{name}:{reason}", f"{name} message dropped: {reason} "
                   f"({self.node_drops[name][reason]} so far)")

    def now_seconds(self) -> float:
        """Node clock (ROS time: simulated under ``use_sim_time``) in seconds.

        Computed like :func:`.conversions.stamp_seconds` of the same instant, so a Float64 input
        at clock time t and a header stamp t give the identical float.
        """
        sec, nanosec = divmod(self.get_clock().now().nanoseconds, 1_000_000_000)
        return float(sec) + 1e-9 * float(nanosec)

    def _stamp(self, stamp: Any) -> float:
        """Header stamp in seconds; the node clock for an unset (zero) stamp."""
        if conversions.is_zero_stamp(stamp):
            return self.now_seconds()
        return conversions.stamp_seconds(stamp)

    # ------------------------------------------------------------------ inputs
    def _on_imu_burst(self, msg: Imu) -> None:
        """Handle ``msg`` and up to ``IMU_BURST - 1`` IMU messages queued behind it.

        rclpy's executor costs more per wake-up than the filter step; at a high IMU rate the
        queued samples are taken here instead, one wake-up for the burst, in arrival order.
        """
        self._on_imu(msg)
        subscription = self._imu_subscription
        for _ in range(IMU_BURST - 1):
            with subscription.handle:
                taken = subscription.handle.take_message(subscription.msg_type, False)
            if taken is None:
                return
            self._on_imu(taken[0])

    def _on_imu(self, msg: Imu) -> None:
        stamp = msg.header.stamp
        t = self._stamp(stamp)
        if conversions.is_zero_stamp(stamp):
            stamp = conversions.seconds_stamp(t)
        omega, acc = conversions.imu_vectors(msg)
        rotation = self.pipeline.inputs.rotation
        if self._imu_std.rotation is not rotation:  # imu.rotation changed
            self._imu_std = conversions.ImuStd(rotation)
        std = self._imu_std(msg)
        estimate = self.pipeline.estimate(t, omega, acc, std, received=self.now_seconds())
        self._log_pipeline_events()
        if estimate is None:
            return  # dropped (logged above), averaged into the next step (filter.rate) or delayed
        if estimate.t != t:  # an earlier sample, released by the input delays
            stamp = conversions.seconds_stamp(estimate.t)
        self.publish_estimate(estimate, stamp)  # first, so its latency excludes the prediction
        self.publish_step(self.pipeline.finish(estimate), stamp)

    def _log_pipeline_events(self) -> None:
        """Log (throttled) filter resets and dropped IMU samples or channels, with the reason.

        Also logs when the automatic averaging of a fast IMU (``filter.rate`` 0) starts.
        """
        rate = self.pipeline.inputs.step_rate
        if rate != self._step_rate:
            self._step_rate = rate
            if rate > 0.0 and self.pipeline.inputs.config.filter_rate == 0.0:
                self.get_logger().warning(
                    f"IMU at {1.0 / self.pipeline.inputs.health['imu'].period:.4g} Hz: averaged "
                    f"to {rate:g} Hz filter steps (filter.rate 0: automatic; see /diagnostics)")
        resets = sum(self.pipeline.resets.values())
        imu = self.pipeline.inputs.health["imu"]
        drops = sum(imu.dropped.values())
        if (resets, drops) == self._logged:
            return
        if resets > self._logged[0]:
            self._warn("filter:reset", f"filter reset: {self.pipeline.last_reset} ({resets} "
                       "so far; see /diagnostics)")
        if drops > self._logged[1]:
            self._warn("imu:drop", f"IMU sample or channel dropped: {imu.last_drop} ({drops} "
                       "so far; see /diagnostics)")
        self._logged = (resets, drops)

    def _on_steering_float(self, msg: Float64) -> None:
        self._steering(self.now_seconds(), float(msg.data))

    def _on_steering_joint(self, msg: JointState) -> None:
        try:
            value = conversions.joint_position(msg, self.joint_name)
        except LookupError:
            self._drop("steering", f"joint {self.joint_name!r} missing")
            return
        self._steering(self._stamp(msg.header.stamp), value)

    def _steering(self, t: float, raw: float) -> None:
        if not self.pipeline.on_steering(t, raw):
            self._warn("steering:bad", "steering sample dropped: "
                       f"{self.pipeline.inputs.health['steering'].last_drop}")

    def _on_speed_float(self, msg: Float64) -> None:
        self._speed(self.now_seconds(), float(msg.data))

    def _on_speed_odometry(self, msg: Odometry) -> None:
        self._speed(self._stamp(msg.header.stamp), conversions.odometry_speed(msg))

    def _on_speed_twist(self, msg: TwistStamped) -> None:
        self._speed(self._stamp(msg.header.stamp), conversions.twist_speed(msg))

    def _speed(self, t: float, speed: float) -> None:
        if not self.pipeline.on_speed(t, speed):
            self._warn("speed:bad", "speed sample dropped: "
                       f"{self.pipeline.inputs.health['speed'].last_drop}")

    # ------------------------------------------------------------------ outputs
    def publish_estimate(self, result: Estimate, stamp: Any) -> None:
        """Publish the estimate of a step (state, a_y, roll and bank), when active."""
        if result.active:
            self._publish(self.state_pub, conversions.state_message, result, stamp,
                          self.frame_id)
            self._publish(self.accel_pub, conversions.lateral_acceleration_message, result,
                          stamp, self.frame_id)
            self._publish(self.roll_pub, conversions.roll_message, result)

    def publish_step(self, result: StepResult, stamp: Any) -> None:
        """Publish the rest of a finished step: prediction and warning level (always).

        With load estimation enabled also ``~/roll_moment_arm`` (every step).
        """
        self.stats.add(result)
        self._publish(self.prediction_pub, conversions.prediction_message, result)
        self._publish(self.warning_pub, conversions.warning_message, result.published_level)
        if self.roll_moment_arm_pub is not None:
            self._publish(self.roll_moment_arm_pub, conversions.roll_moment_arm_message, result)

    def _publish(self, publisher: Any, fill: Callable[..., Any], *args: Any) -> None:
        """Publish ``fill(*args, msg=...)``: the topic's message of the previous step refilled."""
        msg = self._out[publisher] = fill(*args, msg=self._out.get(publisher))
        publisher.publish(msg)

    def publish_diagnostics(self) -> None:
        """Publish one ``/diagnostics`` report (timer callback, ROS time)."""
        try:
            now = self.get_clock().now()
            statuses = self._diagnostics.statuses(self.now_seconds(), self.pipeline,
                                                  self.node_drops, self.errors, self.stats)
            self.stats = FilterStats()
            self.diagnostics_pub.publish(self._diagnostics.array(now.to_msg(), statuses))
        except Exception as exc:  # noqa: BLE001
            self.errors["diagnostics"] += 1
            self._warn("error:diagnostics", f"diagnostics failed: {exc}")

    # ------------------------------------------------------------------ time and parameters
    def _on_clock_jump(self, jump: TimeJump) -> None:
        """Reset on a backward jump of the node clock or a switch of its time source."""
        if jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED,
                                 ClockChange.ROS_TIME_DEACTIVATED):
            self.pipeline.reset("clock source changed")
        elif jump.delta.nanoseconds < 0:
            self.pipeline.reset("clock jump backwards", now=self.now_seconds())
            self._warn("clock", f"clock jumped back {-jump.delta.nanoseconds * 1e-9:.3f} s: "
                       "filter reset")

    def _on_parameters(self, configs: Configs, groups: set, values: dict) -> None:
        """Apply accepted parameter changes without a restart."""
        changes = configs.by_group(groups)
        if changes:
            self.pipeline.configure(**changes)
        self.frame_id = str(values["frame_id"])
        self.joint_name = str(values["steering.joint_name"])
        period_ns = round(float(values["diagnostics_period"]) * 1e9)
        if self._diag_timer.timer_period_ns != period_ns:
            # Changed in place: the report due keeps its time and the next follow at the new
            # period (a timer created anew would start its period again on every set).
            self._diag_timer.timer_period_ns = period_ns
        self.get_logger().info(f"parameters applied ({', '.join(sorted(groups))})")


def _init(args: list[str] | None) -> str | None:
    """``rclpy.init``; the one-line reason when the command line cannot work, else None."""
    try:
        startup.check_params_files(sys.argv if args is None else args)
        rclpy.init(args=args)
    except startup.StartupError as exc:
        return str(exc)
    except _rclpy.UnknownROSArgsError as exc:
        return f"unknown ROS arguments {exc}"
    except RuntimeError as exc:  # rcl's RCLError: a -p rule or params file it rejects
        return startup.error_text(exc)
    return None


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run roll_predictor roll_predictor_node``.

    Exit status 1, after one FATAL log line, when the command line (``--params-file``, ``-p``)
    or the parameters are invalid.
    """
    logger = rclpy.logging.get_logger(NODE_NAME)
    problem = _init(args)
    if problem is not None:
        logger.fatal(problem)
        return 1
    node = None
    try:
        node = RollPredictorNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as exc:
        logger.fatal(f"invalid parameters: {exc}")
        return 1
    finally:
        _clean_up(node)
    return 0


def _clean_up(node: RollPredictorNode | None) -> None:
    """Destroy the node and shut rclpy down, deaf to further Ctrl-C meanwhile.

    A Ctrl-C on ``ros2 launch`` reaches the node twice (from the terminal, then forwarded by
    launch); the second must not interrupt the clean-up (a KeyboardInterrupt traceback and exit
    status -2). The default SIGINT handler is back afterwards.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


if __name__ == "__main__":
    raise SystemExit(main())
