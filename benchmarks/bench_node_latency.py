"""End-to-end latency of the roll_predictor node against an rclpy echo node.

    .venv/bin/python benchmarks/bench_node_latency.py                  # 10 min soak at 1 kHz
    .venv/bin/python benchmarks/bench_node_latency.py --soak-seconds 60
    .venv/bin/python benchmarks/bench_node_latency.py --soak-seconds 0 --filter-rate 0 100
    .venv/bin/python benchmarks/bench_node_latency.py --soak-seconds 0 --learning off

The node under test runs in its own process (as ``ros2 run`` would start it), driven from this
process: steering and speed (std_msgs/Float64) at 50 Hz and sensor_msgs/Imu at 100 Hz and
1 kHz, stamped with the system clock; the latency is the time from publishing an Imu message
to receiving the ``~/state`` message carrying its stamp (CLOCK_MONOTONIC, shared by both
processes). The reference is an rclpy echo node in a process of its own that republishes
each Imu as one nav_msgs/Odometry with the same stamp: its latency is the floor of rclpy and
the middleware on this machine, measured in the same run. Reported: p50 and p99 latency,
lost messages, the server process's CPU share (``time.process_time`` over wall time, in % of
one core) and, for the node, RSS (``/proc/self/status`` VmRSS) at start and after the soak.
Goals: at 100 Hz the node's CPU share at most 2 x the echo's and its p50 latency at most
1.2 x the echo's (printed as "node/echo at 100 Hz"); at 1 kHz nothing lost, below one core, and
no RSS growth over the soak.

``--filter-rate R ...`` runs the node once per value of ``filter.rate`` (0: a filter step per
IMU sample; e.g. 100: the samples of each 10 ms averaged into one step), printed per value as
"node CPU at 1 kHz"; it counts only when the node did receive about 1000 Imu messages a
second, printed next to it. For the node, "lost" is then counted on the node's side: IMU
messages it never received (its ``received`` counter against those sent), and its
``missing (stamp gaps)`` count, from the stamps alone, is printed next to it (the Imu stamps
are nominal, start + i / rate, so a gap means a lost message); latency is measured on the
outputs there are (one per filter step). ``--learning on|off`` sets
``load_estimation.enabled`` of the node (default: the shipped default, on). ``--baseline
CHECKOUT`` also runs the node of another checkout (``git worktree add /tmp/base main``) right
after this one's, per ``filter.rate``, so the two are compared in one run on one machine load.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

WARMUP_S = 5.0
PHASE_S = 10.0
INPUT_RATE_HZ = 50.0


# ---------------------------------------------------------------------------- server side
def _rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return -1


_NODE = []  # the node under test, for its IMU counters


def _report() -> None:
    """Print process CPU time (all threads), monotonic time, RSS and IMU counters (JSON)."""
    status = {"cpu": time.process_time(), "wall": time.monotonic(), "rss_kib": _rss_kib()}
    if _NODE:
        health = _NODE[0].pipeline.inputs.health["imu"]
        status.update(received=health.received, missing=health.missing)
    print(json.dumps(status), flush=True)


def _answer_stdin() -> None:
    """Thread: one status line per line read on stdin (works while the executor waits)."""
    for _ in sys.stdin:
        _report()


def serve(kind: str, filter_rate: float = 0.0, learning: bool = True) -> None:
    """Run the node under test (``node``) or the echo node (``echo``) until SIGINT."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    rclpy.init()
    if kind == "node":
        from roll_predictor.ros.node import RollPredictorNode
        node = RollPredictorNode(parameter_overrides=[
            Parameter("filter.rate", value=float(filter_rate)),
            Parameter("load_estimation.enabled", value=learning)])
        _NODE.append(node)
    else:
        from nav_msgs.msg import Odometry
        from rclpy.qos import QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import Imu

        node = Node("imu_echo")
        pub = node.create_publisher(Odometry, "~/state", QoSProfile(depth=100))

        def echo(msg: Imu) -> None:
            out = Odometry()
            out.header = msg.header
            out.twist.twist.angular.z = msg.angular_velocity.z
            pub.publish(out)
        qos = copy.copy(qos_profile_sensor_data)
        qos.depth = 100  # as the node's input QoS
        node.create_subscription(Imu, "imu/data", echo, qos)
    threading.Thread(target=_answer_stdin, daemon=True).start()
    _report()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


# ---------------------------------------------------------------------------- driver side
class Server:
    """A server process (``--serve kind``) with its JSON status lines.

    ``repo``: the checkout whose node (and copy of this script) the process runs.
    """

    def __init__(self, kind: str, filter_rate: float = 0.0, learning: bool = True,
                 repo: Path = REPO) -> None:
        script = repo / "benchmarks" / Path(__file__).name
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [str(repo)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                           if p and Path(p).resolve() != REPO])}
        self.proc = subprocess.Popen([sys.executable, str(script), "--serve", kind,
                                      "--filter-rate", str(filter_rate),
                                      "--learning", "on" if learning else "off"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     cwd=repo, env=env)
        self.first = self._line()

    def _line(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("server exited")
        return json.loads(line)

    def status(self) -> dict:
        """Ask for and return the server's current CPU time, wall time and RSS."""
        self.proc.stdin.write("\n")
        self.proc.stdin.flush()
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError("server exited")
            if line.startswith("{"):
                return json.loads(line)

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class Driver:
    """Publishes inputs and matches each output with its Imu message by stamp."""

    def __init__(self, output_topic: str) -> None:
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, qos_profile_sensor_data
        from sensor_msgs.msg import Imu
        from std_msgs.msg import Float64

        if not rclpy.ok():
            rclpy.init()
        self.node = Node("latency_driver")
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.imu_pub = self.node.create_publisher(Imu, "imu/data", qos_profile_sensor_data)
        self.steer_pub = self.node.create_publisher(Float64, "vehicle/steering_angle", 10)
        self.speed_pub = self.node.create_publisher(Float64, "vehicle/speed", 10)
        self.node.create_subscription(Odometry, output_topic, self._on_output,
                                      QoSProfile(depth=1000))
        self._imu, self._float = Imu(), Float64
        self.sent: dict[int, int] = {}
        self.latencies_ns: list[int] = []
        self.recording = False

    def _on_output(self, msg) -> None:
        now = time.monotonic_ns()
        key = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        sent = self.sent.pop(key, None)
        if sent is not None and self.recording:
            self.latencies_ns.append(now - sent)

    def wait_for_server(self, timeout: float = 30.0) -> None:
        deadline = time.monotonic() + timeout
        while self.imu_pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                raise RuntimeError("server not discovered")
            self.executor.spin_once(timeout_sec=0.05)
        self.run(100.0, 1.0, record=False)  # matching of the output side, filter activation

    def run(self, rate: float, seconds: float, record: bool = True) -> dict:
        """Publish Imu at ``rate`` for ``seconds``; return sent/received/latency figures."""
        self.latencies_ns = []
        self.recording = record
        self.sent.clear()
        period_ns = int(1e9 / rate)
        input_every = max(1, round(rate / INPUT_RATE_HZ))
        start = time.monotonic_ns()
        self._stamp0, self._period_ns = time.time_ns(), period_ns
        next_ns, n_sent, i = start, 0, 0
        end = start + int(seconds * 1e9)
        while next_ns < end:
            now = time.monotonic_ns()
            if now >= next_ns:
                if i % input_every == 0:
                    self.steer_pub.publish(self._float(data=0.01))
                    self.speed_pub.publish(self._float(data=20.0))
                # The first sample after the pause between runs is a gap (filter.max_gap): the
                # node re-initialises on it and publishes no estimate, so it is not tracked.
                self._publish_imu(i, track=i > 0)
                n_sent += i > 0
                i += 1
                next_ns += period_ns
                continue
            self.executor.spin_once(timeout_sec=min(0.0005, (next_ns - now) * 1e-9))
        drain = time.monotonic() + 2.0
        while self.sent and time.monotonic() < drain:
            self.executor.spin_once(timeout_sec=0.01)
        lost = len(self.sent)
        return {"rate": rate, "sent": n_sent, "lost": lost, "latencies_ns": self.latencies_ns}

    def _publish_imu(self, i: int, track: bool = True) -> None:
        msg = self._imu
        wall = self._stamp0 + i * self._period_ns  # nominal stamps: a gap is a lost sample
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(wall, 1_000_000_000)
        msg.angular_velocity.z = 0.01
        msg.linear_acceleration.y = 0.2
        msg.linear_acceleration.z = 9.81
        if track:
            self.sent[wall] = time.monotonic_ns()
        self.imu_pub.publish(msg)

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()


def _percentile(values: list[int], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] * 1e-6


def measure(kind: str, rates: list[float], seconds: float, soak: float,
            filter_rate: float = 0.0, learning: bool = True, repo: Path = REPO) -> dict:
    """Latency per rate (and the soak, for the node) of one server kind (``repo``'s node)."""
    server = Server(kind, filter_rate, learning, repo)
    topic = "/roll_predictor/state" if kind == "node" else "/imu_echo/state"
    driver = Driver(topic)
    out: dict = {"rss_start_kib": server.first["rss_kib"]}
    try:
        driver.wait_for_server()
        for rate in rates:
            driver.run(rate, WARMUP_S, record=False)  # fill the (speed, dt) model caches
            before = server.status()
            res = driver.run(rate, seconds)
            after = server.status()
            cpu = (after["cpu"] - before["cpu"]) / (after["wall"] - before["wall"])
            lost = res["lost"]
            if "received" in after:  # the node: messages it never got, and its stamp count
                lost = res["sent"] + 1 - (after["received"] - before["received"])
            wall = after["wall"] - before["wall"]
            received = after.get("received", 0) - before.get("received", 0)
            handled = received if "received" in after else res["sent"] - res["lost"]
            out[rate] = {"p50_ms": _percentile(res["latencies_ns"], 0.5),
                         "p99_ms": _percentile(res["latencies_ns"], 0.99),
                         "sent": res["sent"], "lost": lost, "cpu_pct": 100 * cpu,
                         "missing": after.get("missing", 0) - before.get("missing", 0),
                         "rx_hz": received / wall if "received" in after else math.nan,
                         "us_per_msg": 1e6 * (after["cpu"] - before["cpu"]) / max(handled, 1)}
        out["rss_before_soak_kib"] = server.status()["rss_kib"]
        if soak > 0:
            res = driver.run(1000.0, soak)
            out["soak"] = {"seconds": soak, "sent": res["sent"], "lost": res["lost"],
                           "p50_ms": _percentile(res["latencies_ns"], 0.5),
                           "p99_ms": _percentile(res["latencies_ns"], 0.99)}
        out["rss_end_kib"] = server.status()["rss_kib"]
    finally:
        driver.close()
        server.stop()
    return out


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, run the echo and the node, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--serve", choices=("node", "echo"), help=argparse.SUPPRESS)
    parser.add_argument("--filter-rate", type=float, nargs="+", default=[0.0],
                        help="filter.rate values of the node runs [Hz] (default 0)")
    parser.add_argument("--seconds", type=float, default=PHASE_S,
                        help="measurement time per rate [s] (default %(default)s)")
    parser.add_argument("--soak-seconds", type=float, default=600.0,
                        help="1 kHz soak of the node before the final RSS [s] (default 600)")
    parser.add_argument("--learning", choices=("on", "off"), default="on",
                        help="load_estimation.enabled of the node (default on, the shipped one)")
    parser.add_argument("--baseline", type=Path, metavar="CHECKOUT",
                        help="also run the node of this checkout (e.g. a git worktree of main) "
                        "after this one's, per filter.rate, for figures side by side")
    args = parser.parse_args(argv)
    learning = args.learning == "on"
    if args.serve:
        serve(args.serve, args.filter_rate[0], learning)
        return 0
    rates = [100.0, 1000.0]
    checkouts = [("", REPO)] + ([("main ", args.baseline.resolve())] if args.baseline else [])
    echo = measure("echo", rates, args.seconds, soak=0.0)
    nodes = {(label, f): measure("node", rates, args.seconds, soak=args.soak_seconds,
                                 filter_rate=f, learning=learning, repo=repo)
             for f in args.filter_rate for label, repo in checkouts}
    print(f"End-to-end latency Imu in -> output out ({args.seconds:g} s per rate, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, learning "
          f"{args.learning}" + (f"; 'main': the node of {args.baseline}" if args.baseline
                               else "") + ")")
    print(f"{'server':24} {'rate':>6} {'p50 ms':>8} {'p99 ms':>8} {'sent':>7} {'lost':>5} "
          f"{'missing':>7} {'rx Hz':>7} {'CPU %':>6} {'us/msg':>7}")
    runs = [("echo", echo)] + [(f"node {label}filter.rate={f:g}", res)
                               for (label, f), res in nodes.items()]
    for name, res in runs:
        for rate in rates:
            r = res[rate]
            print(f"{name:24} {rate:6.0f} {r['p50_ms']:8.3f} {r['p99_ms']:8.3f} "
                  f"{r['sent']:7d} {r['lost']:5d} {r.get('missing', 0):7d} "
                  f"{r.get('rx_hz', math.nan):7.0f} {r['cpu_pct']:6.1f} {r['us_per_msg']:7.0f}")
    print("CPU %: the server process's CPU time (all its threads: executor, DDS) over wall "
          "time, in % of one core; rx Hz: Imu messages the node received per second; us/msg: "
          "that CPU time per Imu message handled (the node's received count, the echo's "
          "outputs), the figure that holds when the machine cannot give a server the CPU "
          "it asks for")
    ok = True
    for (label, f), res in nodes.items():
        r = res[1000.0]  # a 1 kHz IMU: nothing lost, below one core
        share_ok = r["cpu_pct"] < 100.0 and r["rx_hz"] >= 0.95 * 1000.0 and r["lost"] == 0
        per_msg = 1e4 * r["cpu_pct"] / r["rx_hz"] if r["rx_hz"] > 0 else math.nan
        print(f"node {label}CPU at 1 kHz, filter.rate={f:g}: {r['cpu_pct']:.1f} % of one core "
              f"at {r['rx_hz']:.0f} Imu/s received, {per_msg:.0f} us per message received, "
              f"{r['lost']} lost (goal < 100 %, none lost): {'met' if share_ok else 'NOT met'}")
        ok &= share_ok or bool(label)
    for (label, f), res in nodes.items():
        if f != args.filter_rate[0]:
            continue
        for rate in rates:
            cpu = res[rate]["cpu_pct"] / echo[rate]["cpu_pct"]
            p50 = res[rate]["p50_ms"] / echo[rate]["p50_ms"]
            per_msg = res[rate]["us_per_msg"] / echo[rate]["us_per_msg"]
            goals = " (goals <= 2, <= 1.2)" if rate == 100.0 else ""
            print(f"node {label}/echo at {rate:.0f} Hz: CPU {cpu:.2f}, p50 {p50:.2f}{goals}; "
                  f"CPU per message {per_msg:.2f}")
            if rate == 100.0 and not label:
                ok &= cpu <= 2.0 and p50 <= 1.2
    node = nodes[("", args.filter_rate[0])]
    if "soak" in node:
        s = node["soak"]
        ok &= s["lost"] == 0
        print(f"soak {s['seconds']:g} s at 1 kHz: sent {s['sent']}, lost {s['lost']}, "
              f"p50 {s['p50_ms']:.3f} ms, p99 {s['p99_ms']:.3f} ms")
    growth = node["rss_end_kib"] - node["rss_before_soak_kib"]
    print(f"node RSS: start {node['rss_start_kib'] / 1024:.1f} MiB, before soak "
          f"{node['rss_before_soak_kib'] / 1024:.1f} MiB, after soak "
          f"{node['rss_end_kib'] / 1024:.1f} MiB (growth {growth} KiB)")
    print("goals met" if ok else "goals NOT met")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
