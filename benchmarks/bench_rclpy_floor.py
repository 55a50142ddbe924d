"""The floor under any rclpy node at 1 kHz: CPU of a subscriber whose Imu callback does nothing.

    .venv/bin/python benchmarks/bench_rclpy_floor.py [--rate 1000] [--seconds 10]

A publisher process sends ``sensor_msgs/Imu`` at ``--rate`` for ``--seconds`` (qos sensor
data); this process subscribes with a callback that only counts, spinning a
``SingleThreadedExecutor`` as ``rclpy.spin`` does, once with the parameter services a normal
node has and once without. Printed: messages received, the process's CPU time over wall time
(% of one core, all threads: executor and DDS) and CPU per message. It is what rclpy and the
middleware cost before the node does any work; compare with ``bench_node_latency.py``'s
"node CPU at 1 kHz" on the same machine.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

TOPIC = "floor/imu"


def publish(rate: float, seconds: float) -> None:
    """Publish Imu at ``rate`` [Hz] for ``seconds`` after 2 s of discovery."""
    rclpy.init()
    node = Node("floor_publisher")
    publisher = node.create_publisher(Imu, TOPIC, qos_profile_sensor_data)
    time.sleep(2.0)
    msg, start = Imu(), time.monotonic()
    for i in range(int(rate * seconds)):
        delay = start + i / rate - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
        publisher.publish(msg)
    time.sleep(0.5)
    rclpy.shutdown()


def subscribe(rate: float, seconds: float, parameter_services: bool) -> tuple[int, float, float]:
    """Messages received, % of a core and CPU µs per message of a no-op subscriber."""
    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx)
    node = Node("floor_subscriber", context=ctx, start_parameter_services=parameter_services)
    count = [0]

    def on_imu(_msg: Imu) -> None:
        count[0] += 1

    node.create_subscription(Imu, TOPIC, on_imu, qos_profile_sensor_data)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    child = subprocess.Popen([sys.executable, __file__, "--publish", "--rate", str(rate),
                              "--seconds", str(seconds)])
    first = None
    while child.poll() is None:
        executor.spin_once(timeout_sec=0.1)
        if first is None and count[0]:
            first = (time.process_time(), time.monotonic(), count[0])
    cpu, wall = time.process_time() - first[0], time.monotonic() - first[1]
    received = count[0] - first[2]
    executor.shutdown()
    node.destroy_node()
    ctx.try_shutdown()
    return count[0], 100.0 * cpu / wall, 1e6 * cpu / max(received, 1)


def main() -> int:
    """Print the floor with and without parameter services."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--publish", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.publish:
        publish(args.rate, args.seconds)
        return 0
    sent = int(args.rate * args.seconds)
    print(f"no-op rclpy subscriber, Imu at {args.rate:g} Hz for {args.seconds:g} s "
          f"({os.cpu_count()} cores)")
    for services in (True, False):
        received, share, per = subscribe(args.rate, args.seconds, services)
        print(f"parameter services {'on ' if services else 'off'}: received {received} of "
              f"{sent}, {share:.1f} % of one core, {per:.0f} us CPU per message")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
