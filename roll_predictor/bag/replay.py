"""The node path: the real ``roll_predictor`` node in-process, fed from a bag under sim time.

One executor spins three nodes of one rclpy context: a player (a publisher per played topic and
``/clock``), the :class:`roll_predictor.ros.node.RollPredictorNode` with ``use_sim_time`` and
the replay's parameters, and a recorder subscribed to the node's outputs. Every message goes
through DDS, flow-controlled so that nothing can be dropped and two runs are identical: the
player advances ``/clock`` to each message's receive time; a message the node stamps with its
clock (Float64, unset header stamp) is sent only once the node's clock shows that time, a
stamped one travels together with the clock; the player then waits until the node has consumed
the message before sending the next one. The recorder may lag at most :data:`MAX_LAG` steps
(far below the node's output QoS depth) and holds every output at the end. A lost best-effort
sample is published again after :data:`RETRY` s (a late duplicate is dropped by the node's
duplicate-stamp rule and changes no output).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from ..ros import conversions as cv
from ..ros.node import RollPredictorNode
from . import io
from .csvout import Row, make_row, roll_moment_arm_cells
from .fast import PROGRESS_EVERY, ProgressCallback
from .plan import INPUT_TOPICS, ReplayPlan

#: Seconds to wait for one exchange before publishing again, and tries before giving up.
RETRY = 5.0
TRIES = 4
#: Seconds to wait for discovery of the in-process endpoints.
DISCOVERY_TIMEOUT = 30.0
#: QoS of the player's publishers and the recorder's subscriptions (reliable, deep).
QOS = QoSProfile(depth=1000)

_OUTPUTS = ("state_pub", "accel_pub", "roll_pub", "prediction_pub", "warning_pub",
            "diagnostics_pub", "roll_moment_arm_pub")  # the last only with load estimation enabled

#: Steps the recorder may lag behind the node (well within the node's output QoS depth).
MAX_LAG = 20


def message_class(msgtype: str) -> type:
    """Return the rclpy message class of ``pkg/msg/Name``."""
    package, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


class ReplayNode(RollPredictorNode):
    """The real node, counting the steps it publishes (for flow control only)."""

    def __init__(self, **kwargs: Any) -> None:
        self.steps_published = 0
        self.active_published = 0
        super().__init__(**kwargs)

    def publish_step(self, result: Any, stamp: Any) -> None:
        """Publish as the node does, then count."""
        super().publish_step(result, stamp)
        self.steps_published += 1
        self.active_published += int(result.active)

    def consumed(self, name: str) -> int:
        """Messages of input ``name`` the node has handled (used, dropped or failed)."""
        return (self.pipeline.inputs.health[name].received + self.errors[name]
                + sum(self.node_drops[name].values()))


@dataclass
class _Recorder:
    """The node's outputs as received, in arrival order per topic."""

    node: Node
    #: The configured vehicle's h_s [m]: the CSV's roll_moment_arm without load estimation.
    configured_arm: float = float("nan")
    outputs: dict[str, list] = field(default_factory=lambda: {
        "state": [], "accel": [], "roll": [], "prediction": [], "warning": [],
        "diagnostics": [], "roll_moment_arm": []})
    topics: dict[str, tuple[str, str]] = field(default_factory=dict)

    def subscribe(self, name: str, msg_class: type, topic: str) -> None:
        self.topics[name] = (topic, _ros_type(msg_class))
        self.node.create_subscription(msg_class, topic, self.outputs[name].append, QOS)

    def behind(self, steps: int, active: int) -> int:
        """Return the number of steps whose outputs have not all arrived yet."""
        out = self.outputs
        arms = steps - len(out["roll_moment_arm"]) if "roll_moment_arm" in self.topics else 0
        return max(steps - len(out["prediction"]), steps - len(out["warning"]),
                   active - len(out["state"]), active - len(out["accel"]),
                   active - len(out["roll"]), arms)

    def rows(self) -> list[Row]:
        """Join the outputs step by step (the k-th active step has the k-th state).

        ``~/roll_moment_arm``, when published, has one message per step like ``~/prediction``.
        """
        states, accels = iter(self.outputs["state"]), iter(self.outputs["accel"])
        rolls = iter(self.outputs["roll"])
        arms = iter(self.outputs["roll_moment_arm"])
        enabled = "roll_moment_arm" in self.topics
        rows = []
        for msg in self.outputs["prediction"]:
            prediction = cv.parse_prediction(msg)
            load = cv.parse_roll_moment_arm(next(arms)) if enabled else None
            arm = roll_moment_arm_cells(load, self.configured_arm)
            if prediction["active"] == 1.0:
                state = cv.state_from_message(next(states))
                rows.append(make_row(prediction, state, next(accels).accel.accel.linear.y,
                                     arm, cv.parse_roll(next(rolls))))
            else:
                rows.append(make_row(prediction, None, None, arm))
        return rows

    def write(self, writer: io.BagWriter) -> None:
        """Write every output, timestamped with its message time (deterministic).

        Header stamps for ``~/state``, ``~/lateral_acceleration`` and ``/diagnostics``; the
        step stamp of ``~/prediction`` and ``~/roll_moment_arm``, and of the same step's
        prediction for ``~/warning_level`` (one of each per step, in order).
        """
        out = self.outputs
        step_ns = [int(round(msg.data[0] * 1e9)) for msg in out["prediction"]]
        records = []
        for name, messages in out.items():
            for k, msg in enumerate(messages):
                if name == "roll":  # active steps only: its own stamp field
                    ns = int(round(msg.data[0] * 1e9))
                else:
                    ns = (step_ns[k] if name in ("prediction", "warning", "roll_moment_arm")
                          else msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
                records.append((ns, name, msg))
        records.sort(key=lambda r: r[0])
        for ns, name, msg in records:
            topic, msgtype = self.topics[name]
            writer.write(topic, msgtype, ns, serialize_message(msg))


def _unset_stamp(raw: bytes) -> bool:
    """Whether a serialized message that starts with a std_msgs/Header has a zero stamp.

    CDR: 4 bytes of encapsulation header, then ``stamp.sec`` and ``stamp.nanosec``.
    """
    return raw[4:12] == bytes(8)


def make_executor(context: Context) -> Any:
    """Return the fastest available executor: rclpy's EventsExecutor, else single-threaded.

    The EventsExecutor enables :mod:`faulthandler` on ``sys.stderr``, which needs a real file
    descriptor; the process's original stderr is used for that while it is created.
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # an rclpy without it
        return SingleThreadedExecutor(context=context)
    stderr = sys.stderr
    sys.stderr = sys.__stderr__ or stderr
    try:
        return EventsExecutor(context=context)
    finally:
        sys.stderr = stderr


@contextlib.contextmanager
def _discovery_off() -> Iterator[None]:
    """No discovery beyond this context's own participant while it is initialised.

    The player, the node and the recorder share one DDS participant, so they still match;
    other processes (another replay, a live robot in the same domain) cannot interfere.
    """
    key = "ROS_AUTOMATIC_DISCOVERY_RANGE"
    old = os.environ.get(key)
    os.environ[key] = "OFF"
    try:
        yield
    finally:
        if old is None:
            del os.environ[key]
        else:
            os.environ[key] = old


def _ros_type(msg_class: type) -> str:
    package = msg_class.__module__.split(".")[0]
    return f"{package}/msg/{msg_class.__name__}"


class _Session:
    """Context, nodes and executor of one replay."""

    def __init__(self, plan: ReplayPlan, domain_id: int | None) -> None:
        self.context = Context()
        with _discovery_off():
            rclpy.init(args=[], context=self.context, domain_id=domain_id)
        try:
            self._create(plan)
        except BaseException:
            self.context.try_shutdown()
            raise

    def _create(self, plan: ReplayPlan) -> None:
        overrides = [Parameter(k, value=list(v) if isinstance(v, tuple) else v)
                     for k, v in plan.flat.items()]
        overrides.append(Parameter("use_sim_time", value=True))
        self.node = ReplayNode(context=self.context, parameter_overrides=overrides)
        options = {"context": self.context, "start_parameter_services": False,
                   "enable_rosout": False}
        self.player = Node("roll_predictor_replay_player", **options)
        self.clock_ns = -1
        self.clock_pub = self.player.create_publisher(Clock, "/clock", QOS)
        self.pubs = {topic: self.player.create_publisher(message_class(plan.types[name]),
                                                         INPUT_TOPICS[name], QOS)
                     for topic, name in plan.sources.items()}
        self.recorder = _Recorder(Node("roll_predictor_replay_recorder", **options),
                                  plan.configs.vehicle.roll_moment_arm)
        for pub, attr in self.outputs():
            self.recorder.subscribe(attr[:-4], pub.msg_type, pub.topic_name)
        self.executor = make_executor(self.context)
        for node in (self.node, self.player, self.recorder.node):
            self.executor.add_node(node)

    def outputs(self) -> list[tuple[Any, str]]:
        """Return ``(publisher, attribute)`` of the node's outputs (roll_moment_arm if made)."""
        return [(getattr(self.node, attr), attr) for attr in _OUTPUTS
                if getattr(self.node, attr) is not None]

    def spin_until(self, condition: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``condition()``; False after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def exchange(self, send: Callable[[], None], done: Callable[[], bool], what: str) -> None:
        """``send()`` until ``done()`` (at most :data:`TRIES` times)."""
        for _ in range(TRIES):
            send()
            if self.spin_until(done, RETRY):
                return
        raise RuntimeError(f"replay: no response to {what} after {TRIES * RETRY:.0f} s")

    def discover(self) -> None:
        pubs = [self.clock_pub, *self.pubs.values(), *(pub for pub, _ in self.outputs())]
        if not self.spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs),
                               DISCOVERY_TIMEOUT):
            raise RuntimeError("replay: in-process discovery timed out "
                               "(check ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE)")

    def _clock_message(self, ns: int) -> Clock:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        return msg

    def _clock_shows(self, ns: int) -> Callable[[], bool]:
        clock = self.node.get_clock()
        return lambda: clock.now().nanoseconds == ns

    def play(self, topic: str, name: str, msgtype: str, recv_ns: int, raw: bytes) -> None:
        """Play one message received at ``recv_ns``, with ``/clock`` advanced to it.

        Messages the node stamps with its clock (Float64, unset header stamps) are sent only
        once the node's clock shows their time; stamped ones travel together with the clock.
        """
        clock_msg = self._clock_message(recv_ns) if recv_ns > self.clock_ns else None
        if clock_msg is not None and (msgtype == io.FLOAT64_TYPE or _unset_stamp(raw)):
            self.exchange(lambda: self.clock_pub.publish(clock_msg),
                          self._clock_shows(recv_ns), f"/clock {recv_ns} ns")
            clock_msg = None
        node, pub = self.node, self.pubs[topic]
        target = node.consumed(name) + 1
        clock_ok = self._clock_shows(recv_ns) if clock_msg is not None else (lambda: True)

        def send() -> None:
            if clock_msg is not None:
                self.clock_pub.publish(clock_msg)
            pub.publish(raw)
        self.exchange(send, lambda: node.consumed(name) >= target and clock_ok(),
                      f"{topic} message")
        self.clock_ns = max(self.clock_ns, recv_ns)
        if self.lag() > MAX_LAG:
            self.catch_up()

    def lag(self) -> int:
        """Return the number of steps whose outputs the recorder has not fully received."""
        return self.recorder.behind(self.node.steps_published, self.node.active_published)

    def catch_up(self) -> None:
        """Spin until the recorder holds every output published so far."""
        if not self.spin_until(lambda: self.lag() == 0, RETRY * TRIES):
            raise RuntimeError("replay: the recorder is missing outputs of the node")

    def close(self) -> None:
        self.executor.shutdown()
        for node in (self.node, self.player, self.recorder.node):
            node.destroy_node()
        self.context.try_shutdown()


def run_node(plan: ReplayPlan, out_bag: str | None = None, storage: str = "mcap",
             domain_id: int | None = None, progress: ProgressCallback | None = None
             ) -> tuple[list[Row], float]:
    """Replay ``plan`` through the real node; returns the rows and the wall time [s] taken.

    Args:
        plan: bag, parameters and topic matching (:func:`.plan.make_plan`).
        out_bag: record the node's outputs (and ``/diagnostics``) into this new bag.
        storage: storage plugin of ``out_bag``.
        domain_id: ROS domain of the replay (default: ``ROS_DOMAIN_ID``). Discovery is off
            beyond the replay's own participant, so concurrent replays do not mix even in
            one domain; parallel evaluation still gives each its own.
        progress: ``progress(done, total)`` every few hundred messages.
    """
    start = time.perf_counter()
    session = _Session(plan, domain_id)
    try:
        session.discover()
        total = plan.message_count
        messages = io.read_messages(plan.bag, plan.sources)
        for i, (topic, msgtype, recv_ns, raw) in enumerate(messages):
            if progress is not None and i % PROGRESS_EVERY == 0:
                progress(i, total)
            session.play(topic, plan.sources[topic], msgtype, recv_ns, bytes(raw))
        session.catch_up()
        if progress is not None:
            progress(total, total)
        rows = session.recorder.rows()
        if out_bag:
            with io.BagWriter(out_bag, storage) as writer:
                session.recorder.write(writer)
    finally:
        session.close()
    return rows, time.perf_counter() - start
