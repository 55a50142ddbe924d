"""Benchmark of the bag replay: real-time factors of the node path and the fast path.

    python benchmarks/bench_replay.py [--minutes 10] [--folder-bags 4] [--keep DIR]
    python benchmarks/bench_replay.py --floor BAG
    python benchmarks/bench_replay.py --against REV [--bag BAG] [--rounds 3]
    python benchmarks/bench_replay.py --stalls

Generates a ``--minutes`` long 100 Hz bag of random normal driving (loaded truck) and times
``roll-predictor replay`` on it as a fresh process (start-up, imports and discovery included),
through the node and with ``--fast``; then ``roll-predictor evaluate`` on a folder of
``--folder-bags`` bags of a quarter of that length each, in parallel processes, both paths.
Real-time factor = seconds of bag / seconds of wall time. Targets: node path >= 10x,
fast path >= 200x.

It then prints the floor of the stack the product runs on for the long bag, what no fast path
built on it can go below on one core: a fresh interpreter importing numpy, filterpy and
rosbags; reading the input messages' raw bytes; and one bare ``filterpy.kalman.predict`` +
``update`` per IMU sample at the shipped filter's size (its own discrete model, measurement
Jacobian and noise), and what that leaves of the 200x budget per IMU sample, for comparison
with the shipped filter step (``bench_estimator.py``) and horizon (``bench_prediction.py``).

``--against REV`` compares this tree with the git revision ``REV`` side by side on one bag
(``--bag``, else a ``--minutes`` long ``roll-predictor simulate normal_driving`` bag of the loaded
preset): a temporary ``git worktree`` of ``REV``, then ``replay --fast`` with the shipped
defaults from each tree in turn (numba caches filled first), interleaved, ``--rounds`` rounds;
each replay's CPU time (user + system of the child process) gives its real-time factor per
core, and the median of the rounds the ratio. Then the per-call cost of the filter step
(``RollEstimator.predict`` + ``update``), the horizon (``Predictor.predict``) and the axle
learning (``AxleSplit.learn``), timed inside a ``run_core`` drive of 60 s with a near-limit
curve, in each tree (thread CPU time); and
(``--stalls`` alone) the start-up of this tree's pipeline, which compiles or loads the kernels
ahead, and its first steps, from a cold and a warm numba cache (fresh processes).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from filterpy.kalman import predict, update

from roll_predictor.bag import io
from roll_predictor.bag.io import bag_info, write_simulation
from roll_predictor.estimation.estimator import RollEstimator
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant import random_normal_driving, simulate

CLI = [sys.executable, "-m", "roll_predictor"]
#: Compiles (or loads) a tree's kernels into its numba cache, where it has them.
PRIME = ("import importlib.util, roll_predictor.pipeline as p\n"
         "if importlib.util.find_spec('roll_predictor.kernels'):\n"
         "    from roll_predictor.kernels import compiler; compiler.warm_up()")


def make_bag(path: Path, seconds: float, seed: int) -> float:
    """Simulate random normal driving into ``path``; return the bag duration [s]."""
    result = simulate(random_normal_driving(seconds, seed=seed), PRESETS["paper_loaded"],
                      seed=seed)
    write_simulation(result, path)
    return bag_info(path).duration


def timed(args: list[str]) -> float:
    """Run a CLI command; return its wall time [s] (``CalledProcessError`` if it fails)."""
    start = time.perf_counter()
    subprocess.run(CLI + args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env={**os.environ, "MPLBACKEND": "Agg"})
    return time.perf_counter() - start


def report(label: str, bag_seconds: float, wall: float) -> None:
    print(f"  {label:<34} {bag_seconds:7.0f} s of bag in {wall:6.1f} s wall: "
          f"{bag_seconds / wall:6.1f}x real time")


def fresh_imports() -> float:
    """Median wall time [s] of a fresh interpreter importing numpy, filterpy and rosbags."""
    code = "import numpy, filterpy.kalman, rosbags.highlevel"
    walls = []
    for _ in range(3):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        walls.append(time.perf_counter() - start)
    return statistics.median(walls)


def raw_read(bag: Path) -> tuple[float, int, int]:
    """Wall time [s] to read the raw bytes of the input messages; (time, messages, IMU)."""
    topics = [io.IMU_TOPIC, io.STEERING_TOPIC, io.SPEED_TOPIC]
    start = time.perf_counter()
    kinds = [topic for topic, _, _, _ in io.read_messages(bag, topics)]
    return time.perf_counter() - start, len(kinds), kinds.count(io.IMU_TOPIC)


def bare_filter(steps: int) -> tuple[float, int]:
    """Wall time [s] of ``steps`` bare filterpy predict + update at the shipped filter's size."""
    est = RollEstimator(PRESETS["paper_loaded"])
    est.predict(0.01, 22.0, 0.0)
    est.predict(0.01, 22.0, 0.0)  # active, with the model of 22 m/s and 100 Hz
    model, names = est.model, ("yaw_rate", "roll_rate", "lateral_accel")
    _, h = est.expected(names)
    r = np.diag(np.square([est.config.noise.measurement_std(n) for n in names]))
    x, p, z = est.x.copy(), est.P.copy(), np.zeros(len(names))
    start = time.perf_counter()
    for _ in range(steps):
        x, p = predict(x, p, model.F, model.Q, B=model.G, u=0.0)
        x, p = update(x, p, z, r, h)
    return time.perf_counter() - start, est.n


def stack_floor(bag: Path, duration: float) -> None:
    """Print the floor of the stack for ``bag`` against the 200x budget."""
    budget = duration / 200.0
    imports = fresh_imports()
    read, messages, imu = raw_read(bag)
    kalman, n = bare_filter(imu)
    floor = imports + read + kalman
    left = (budget - floor) / imu
    print(f"floor of the stack (one core); 200x is {budget:.2f} s of wall for this bag:")
    rows = (("fresh interpreter importing numpy, filterpy, rosbags", imports),
            (f"raw bytes of the {messages} input messages", read),
            (f"bare filterpy predict+update per IMU sample ({imu} x "
             f"{1e6 * kalman / imu:.1f} us, {n} states, 3 channels)", kalman))
    for label, seconds in rows:
        print(f"  {label:<86} {seconds:5.2f} s")
    print(f"  floor: {floor:.2f} s = {duration / floor:.0f}x real time, before any decoding, "
          "input rule, horizon, warning or CSV row")
    print(f"  left per IMU sample at 200x: {1e6 * left:.1f} us, against the shipped core's "
          "filter step (bench_estimator.py) and its horizon prediction every "
          "prediction.period (bench_prediction.py)")


def cpu_timed(args: list[str], tree: Path) -> float:
    """Run a CLI command with ``roll_predictor`` from ``tree``; return its CPU time [s]."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(CLI + args, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   cwd=tree, env={**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(tree)})
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def call_costs() -> dict[str, float]:
    """Mean CPU time [us] per call of the filter step, horizon and axle learning in a drive."""
    from roll_predictor.offline import run_core
    from roll_predictor.prediction.axle_tyres import AxleSplit
    from roll_predictor.prediction.horizon import Predictor

    spent: dict[str, list[float]] = {}

    def timing(owner, name, label):
        method = getattr(owner, name)

        def timed_call(*args, **kwargs):
            start = time.thread_time()
            out = method(*args, **kwargs)
            spent.setdefault(label, []).append(time.thread_time() - start)
            return out
        setattr(owner, name, timed_call)

    for owner, name, label in ((RollEstimator, "predict", "filter predict"),
                               (RollEstimator, "update", "filter update"),
                               (Predictor, "predict", "horizon"),
                               (AxleSplit, "learn", "axle learning")):
        timing(owner, name, label)
    truck = PRESETS["paper_loaded"]
    run_core(simulate(random_normal_driving(60.0, seed=2, near_limit=1), truck, seed=2), truck)
    costs = {label: 1e6 * statistics.fmean(times) for label, times in spent.items()}
    costs["filter step"] = costs["filter predict"] + costs["filter update"]
    return costs


def first_steps() -> dict[str, float]:
    """Seconds to make the pipeline (kernels warmed up) and of its first and typical steps."""
    from roll_predictor.offline import events, feed
    from roll_predictor.pipeline import RollPipeline

    truck = PRESETS["paper_loaded"]
    samples = list(events(simulate(random_normal_driving(5.0, seed=4), truck, seed=4)))
    start, cpu = time.perf_counter(), time.process_time()
    pipeline = RollPipeline(truck)
    made, made_cpu = time.perf_counter() - start, time.process_time() - cpu
    steps = []
    for t, name, value in samples:
        start = time.perf_counter()
        if feed(pipeline, t, name, value) is not None:
            steps.append(time.perf_counter() - start)
    return {"made": made, "made_cpu": made_cpu, "first": max(steps[:3]),
            "typical": statistics.median(steps)}


def stalls(tree: Path) -> list[dict[str, float]]:
    """:func:`first_steps` in fresh processes from a cold, then a warm numba cache."""
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as cache:
        env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": cache}
        return [json.loads(subprocess.run([sys.executable, __file__, "--first-steps"], env=env,
                                          check=True, capture_output=True, text=True).stdout)
                for _ in range(2)]


def print_stalls(tree: Path) -> None:
    """Print the start-up and first steps of the pipeline from a cold and a warm numba cache."""
    for cache, times in zip(("cold", "warm"), stalls(tree)):
        print(f"  {cache} numba cache: pipeline made (kernels compiled or loaded ahead) in "
              f"{times['made']:.2f} s wall, {times['made_cpu']:.2f} s CPU; then first IMU "
              f"steps at most {1e3 * times['first']:.1f} ms, median step "
              f"{1e3 * times['typical']:.2f} ms")


def against(revision: str, bag: Path | None, minutes: float, rounds: int) -> None:
    """Print this tree against ``revision`` side by side (module docstring, ``--against``)."""
    here = Path(__file__).resolve().parent.parent
    root = Path(tempfile.mkdtemp(prefix="bench_against_"))
    base = root / "base"
    subprocess.run(["git", "-C", str(here), "worktree", "add", "--detach", str(base), revision],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        if bag is None:
            bag = root / "normal_driving"
            subprocess.run(CLI + ["simulate", "normal_driving", "--duration", str(60 * minutes),
                                  "-o", str(bag)], check=True, stdout=subprocess.DEVNULL)
        bag = bag.resolve()
        duration = bag_info(bag).duration
        print(f"{duration:.0f} s bag {bag}; {os.cpu_count()} CPUs, load average "
              f"{os.getloadavg()[0]:.2f} at the start; this tree against {revision}")
        trees = {"this tree": here, revision: base}
        for tree in trees.values():  # a tree's compiled kernels cached before the rounds
            subprocess.run([sys.executable, "-c", PRIME], check=True, cwd=tree,
                           env={**os.environ, "PYTHONPATH": str(tree)})
        cpu: dict[str, list[float]] = {label: [] for label in trees}
        for i in range(rounds):
            for label, tree in trees.items():
                seconds = cpu_timed(["replay", str(bag), "--fast", "--csv",
                                     str(root / f"{i}.csv")], tree)
                cpu[label].append(seconds)
                print(f"  round {i + 1} {label:<10} replay --fast: {seconds:6.1f} s CPU, "
                      f"{duration / seconds:6.1f}x real time per core")
        median = {label: statistics.median(times) for label, times in cpu.items()}
        print(f"median: this tree {duration / median['this tree']:.1f}x, {revision} "
              f"{duration / median[revision]:.1f}x real time per core (CPU time); ratio "
              f"{median[revision] / median['this tree']:.2f}x; load average "
              f"{os.getloadavg()[0]:.2f} at the end")
        costs = {}
        for label, tree in trees.items():
            done = subprocess.run([sys.executable, __file__, "--calls"], check=True,
                                  capture_output=True, text=True,
                                  env={**os.environ, "PYTHONPATH": str(tree)})
            costs[label] = json.loads(done.stdout)
        print(f"per call [us] (CPU, in a run_core drive)   {revision:>10} {'this tree':>10}")
        for name in ("filter step", "filter predict", "filter update", "horizon",
                     "axle learning"):
            print(f"  {name:<42} {costs[revision][name]:10.1f} {costs['this tree'][name]:10.1f}")
        print_stalls(here)
    finally:
        subprocess.run(["git", "-C", str(here), "worktree", "remove", "--force", str(base)],
                       check=False)
        shutil.rmtree(root, ignore_errors=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--folder-bags", type=int, default=4)
    parser.add_argument("--keep", type=Path, help="keep the bags and outputs in this directory")
    parser.add_argument("--floor", type=Path, metavar="BAG",
                        help="only print the floor of the stack for this existing bag")
    parser.add_argument("--against", metavar="REV",
                        help="compare with git revision REV side by side (module docstring)")
    parser.add_argument("--bag", type=Path, help="--against: the bag (default: simulate one)")
    parser.add_argument("--rounds", type=int, default=3, help="--against: interleaved rounds")
    parser.add_argument("--stalls", action="store_true",
                        help="only the start-up and first steps, cold and warm numba cache")
    parser.add_argument("--calls", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--first-steps", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.calls or args.first_steps:
        print(json.dumps(call_costs() if args.calls else first_steps()))
        return 0
    if args.stalls:
        print_stalls(Path(__file__).resolve().parent.parent)
        return 0
    if args.against:
        against(args.against, args.bag, args.minutes, args.rounds)
        return 0
    if args.floor:
        stack_floor(args.floor, bag_info(args.floor).duration)
        return 0
    root = args.keep or Path(tempfile.mkdtemp(prefix="bench_replay_"))
    root.mkdir(parents=True, exist_ok=True)
    try:
        start = time.perf_counter()
        long_bag = root / "normal_driving.mcap"
        shutil.rmtree(long_bag, ignore_errors=True)
        duration = make_bag(long_bag, 60.0 * args.minutes, seed=1)
        print(f"bag: {duration:.0f} s at 100 Hz ({time.perf_counter() - start:.0f} s to "
              f"simulate and write), {os.cpu_count()} CPUs")
        csv = str(root / "replay.csv")
        report("replay, node path", duration, timed(["replay", str(long_bag), "--csv", csv]))
        report("replay --fast", duration,
               timed(["replay", str(long_bag), "--csv", csv, "--fast"]))
        stack_floor(long_bag, duration)

        folder = root / "folder"
        shutil.rmtree(folder, ignore_errors=True)
        each = 60.0 * args.minutes / args.folder_bags
        bags = [folder / f"drive_{i}.mcap" for i in range(args.folder_bags)]
        total = sum(make_bag(bag, each, seed=10 + i) for i, bag in enumerate(bags))
        names = [str(b) for b in bags]
        out = str(root / "evaluate")
        report(f"evaluate {len(bags)} bags, node path", total,
               timed(["evaluate", *names, "--out", out]))
        report(f"evaluate {len(bags)} bags, --fast", total,
               timed(["evaluate", *names, "--out", out, "--fast"]))
    finally:
        if args.keep is None:
            shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
