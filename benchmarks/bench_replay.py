"""Benchmark of the bag replay: real-time factors of the node path and the fast path.

    python benchmarks/bench_replay.py [--minutes 10] [--folder-bags 4] [--keep DIR]

Generates a ``--minutes`` long 100 Hz bag of random normal driving (loaded truck) and times
``roll-predictor replay`` on it as a fresh process (start-up, imports and discovery included),
through the node and with ``--fast``; then ``roll-predictor evaluate`` on a folder of
``--folder-bags`` bags of a quarter of that length each, in parallel processes, both paths.
Real-time factor = seconds of bag / seconds of wall time. Targets: node path >= 10x,
fast path >= 200x.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from roll_predictor.bag.io import bag_info, write_simulation
from roll_predictor.plant import random_normal_driving, simulate
from roll_predictor.vehicle import PRESETS

CLI = [sys.executable, "-m", "roll_predictor"]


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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--folder-bags", type=int, default=4)
    parser.add_argument("--keep", type=Path, help="keep the bags and outputs in this directory")
    args = parser.parse_args()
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
