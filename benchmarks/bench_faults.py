"""Recovery from each sensor fault class of issue 15, through the core or the node.

After the fault stops, how long until the outputs are normal again, and how many were lost.

    .venv/bin/python benchmarks/bench_faults.py            # core pipeline, two drives
    .venv/bin/python benchmarks/bench_faults.py --node     # through the real node (rclpy)

The fault classes are :data:`roll_predictor.faults.FAULTS`, injected into simulated drives of the
nonlinear plant (the paper's loaded truck): random ``normal_driving`` at ~24 m/s (fault at
20 s, run until 35 s) and the ``fishhook`` (fault at 3 s, in the middle of the manoeuvre, run
until its end at 7.4 s). The reference is the clean run of the same drive; figures are those
of :func:`roll_predictor.faults.recovery` (roll error excess over the clean run's above 0.5 deg,
LTR error excess above 0.05 or a different warning level count as not normal). ``--node``
publishes the normal_driving window 7-12.5 s (fault at 9 s) and the whole fishhook (fault at
3 s) to a ``RollPredictorNode`` in this process through real publishers and subscriptions (the
harness of ``test/test_node.py``) and measures on its ``~/prediction`` and ``~/state`` messages.

Both modes then restart the filter in the middle of a steady turn (40 km/h on the 70.8 m
circle, 3.2 deg of roll, restart at 15 s, run until 45 s) and on a straight, once per class of
:data:`roll_predictor.faults.RESETS` (an IMU gap, a speed outage, stamps an hour ahead, a
time jump back, a cold start), and print :func:`roll_predictor.faults.restart`: how long until
the roll is within 0.05 deg of the clean run's, and the largest roll and yaw-rate difference
from 5 s after the restart on.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.offline import events, feed  # noqa: E402
from roll_predictor.pipeline import RollPipeline  # noqa: E402
from roll_predictor.plant import faults, simulate  # noqa: E402
from roll_predictor.plant.scenarios import KMH, quasi_steady_turn  # noqa: E402

VEHICLE = PRESETS["paper_loaded"]
DRIVES = {"normal_driving": (20.0, 35.0), "fishhook": (3.0, math.inf)}  # fault start, run end
NODE_WINDOW = (9.0, 12.5)  # normal_driving through the node: fault start, window end
RESTART_AT, RESTART_END = 15.0, 45.0  # s: restart, end of the drive
RESTART_DRIVES = {"steady turn": quasi_steady_turn(70.8, 40 * KMH, 40 * KMH, ramp_time=1.0,
                                                   settle=40.0, hold=1.0, name="steady_turn_45s"),
                  "straight": "straight"}
RESTART_HEADER = ("| drive | restart | back within 0.05 deg after [s] | max roll difference "
                  "from 5 s on [deg] | max yaw-rate difference [rad/s] |\n"
                  "| --- | --- | --- | --- | --- |")


def _run(samples):
    pipeline = RollPipeline(VEHICLE)
    return [s for t, n, v in samples if (s := feed(pipeline, t, n, v)) is not None], pipeline


def _row(fault, result, extra=""):
    time = "never" if math.isinf(result.recovery_time) else f"{result.recovery_time:.2f}"
    return (f"| {fault.name} | {time} | {result.outputs_lost} | {result.false_warning_steps} | "
            f"{math.degrees(result.max_roll_error):.2f} | {extra} |")


HEADER = ("| fault | recovery after it stops [s] | outputs lost | false-warning steps | "
          "max excess roll error after [deg] | what the node did |\n"
          "| --- | --- | --- | --- | --- | --- |")


def _actions(pipeline):
    counts = {**pipeline.resets}
    for name, health in pipeline.inputs.health.items():
        counts.update({f"{name} {k}": v for k, v in health.dropped.items()})
    return ", ".join(f"{k}: {v}" for k, v in sorted(counts.items())) or "-"


def core() -> None:
    """Every fault class on both drives through the core pipeline."""
    for drive, (start, end) in DRIVES.items():
        sim = simulate(drive, VEHICLE, seed=0)
        samples = [e for e in events(sim) if e[0] < end]
        clean, _ = _run(samples)
        print(f"\n{drive}: fault at {start:g} s, {len(clean)} filter steps at 100 Hz (core)\n")
        print(HEADER)
        for fault in faults.FAULTS:
            steps, pipeline = _run(faults.inject(samples, fault, start))
            result = faults.recovery(clean, steps, start, start + fault.duration, sim.truth)
            print(_row(fault, result, _actions(pipeline)))


def _ros() -> None:
    sys.path.insert(0, str(REPO / "test"))
    os.environ.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


def _through_node(samples):
    """Publish ``samples`` (plant time; stamps from T0) to a fresh node; its steps (plant time)."""
    _ros()
    import rclpy
    from rclpy.context import Context
    from test_faults_node import _node_steps, _publish
    from test_node import T0, Harness

    ctx = Context()
    rclpy.init(args=[], context=ctx)
    h = Harness(ctx, steering="joint_state", speed="twist_stamped")
    try:
        _publish(h, [(T0 + t, n, v) for t, n, v in samples])
        steps = _node_steps(h)
    finally:
        h.close()
        ctx.try_shutdown()
    for s in steps:
        s.t -= T0
    return steps


def node() -> None:
    """Run the fault classes through the real node, in this process."""
    _ros()
    import rclpy
    from rclpy.context import Context
    from test_faults_node import _node_steps, _plant_drive, _publish
    from test_node import T0, Harness

    for drive, (start, end), window in (("normal_driving", NODE_WINDOW, (7.0, 12.5)),
                                        ("fishhook", DRIVES["fishhook"], (0.0, math.inf))):
        samples, truth = _plant_drive(drive, *window)
        clean, _ = _run(samples)
        print(f"\n{drive} {window[0]:g}-{min(window[1], end):g} s, fault at {start:g} s, "
              f"{len(clean)} IMU samples (node)\n")
        print(HEADER)
        for fault in faults.FAULTS:
            if drive == "fishhook" and "in range: steering" in fault.name:
                continue
            ctx = Context()
            rclpy.init(args=[], context=ctx)
            h = Harness(ctx, steering="joint_state", speed="twist_stamped")
            try:
                _publish(h, list(faults.inject(samples, fault, T0 + start)))
                result = faults.recovery(clean, _node_steps(h), T0 + start,
                                         T0 + start + fault.duration, truth)
                errors = sum(h.node.errors.values())
                print(_row(fault, result, f"{_actions(h.node.pipeline)}; callback errors "
                                          f"{errors}"), flush=True)
            finally:
                h.close()
                ctx.try_shutdown()


def restarts(through_node=None) -> None:
    """Every restart class in a steady turn and on a straight, against the clean run.

    ``through_node(samples)`` returns the node's steps for the samples (None: the core).
    """
    print(f"\nrestarts at {RESTART_AT:g} s ({'node' if through_node else 'core'})\n")
    print(RESTART_HEADER)
    for drive, scenario in RESTART_DRIVES.items():
        sim = simulate(scenario, VEHICLE, seed=0)
        samples = [e for e in events(sim) if e[0] < RESTART_END]
        clean, _ = _run(samples)
        for reset in faults.RESETS:
            changed = reset.apply(samples, RESTART_AT)
            steps = through_node(changed) if through_node else _run(changed)[0]
            r = faults.restart(clean, steps, reset, RESTART_AT)
            time = "never" if math.isinf(r.recovery_time) else f"{r.recovery_time:.2f}"
            print(f"| {drive} | {reset.name} | {time} | {math.degrees(r.residual):.3f} | "
                  f"{r.yaw_rate_residual:.5f} |", flush=True)


def main(argv: list[str] | None = None) -> int:
    """Parse arguments, print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--node", action="store_true", help="through the real node (rclpy)")
    args = parser.parse_args(argv)
    node() if args.node else core()
    restarts(_through_node if args.node else None)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
