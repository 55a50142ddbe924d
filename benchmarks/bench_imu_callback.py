"""CPU cost of the node's IMU callback at 1 kHz, with and without ``filter.rate`` averaging.

    .venv/bin/python benchmarks/bench_imu_callback.py

The node's ``_on_imu`` callback is called directly (message conversion, the core step,
publishing; no DDS receive, which ``bench_node_latency.py``'s echo node measures) with Imu
messages stamped 1 ms apart, steering and speed at 50 Hz, for ``filter.rate`` 0 (a filter step
per sample) and 100 Hz (the samples of each 10 ms averaged into one step). Printed: process CPU
time per message and the share of one core that is at 1 kHz.
"""

import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402

from roll_predictor.ros import conversions as cv  # noqa: E402
from roll_predictor.ros.node import RollPredictorNode  # noqa: E402


def cost(rate: float, n: int = 10000) -> tuple[float, int]:
    """CPU seconds per message and filter steps, for ``filter.rate = rate``."""
    ctx = Context()
    rclpy.init(args=[], context=ctx)
    node = RollPredictorNode(context=ctx, parameter_overrides=[
        Parameter("filter.rate", value=rate), Parameter("use_sim_time", value=True)])
    msg = Imu()
    msg.linear_acceleration.z, msg.angular_velocity.z = 9.81, 0.01

    def run(count: int, t0: float) -> float:
        start = time.process_time()
        for i in range(count):
            t = t0 + i * 0.001
            if i % 20 == 0:
                node.pipeline.on_steering(t, 0.01)
                node.pipeline.on_speed(t, 20.0)
            msg.header.stamp = cv.seconds_stamp(t)
            node._on_imu(msg)
        return (time.process_time() - start) / count
    try:
        run(3000, 1000.0)  # warm-up: model caches
        steps = node.stats.steps
        return run(n, 1004.0), node.stats.steps - steps
    finally:
        node.destroy_node()
        ctx.try_shutdown()


def main() -> int:
    """Print the cost with and without averaging."""
    print(f"IMU callback at 1 kHz ({os.cpu_count()} cores)")
    for rate in (0.0, 100.0):
        per, steps = cost(rate)
        print(f"filter.rate = {rate:5g} Hz: {per * 1e6:7.1f} us CPU per message, "
              f"{100 * per * 1000:5.1f} % of a core at 1 kHz, {steps} filter steps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
