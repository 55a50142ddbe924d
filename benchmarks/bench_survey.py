"""Fleet survey throughput: a simulated fleet surveyed on a local Dask cluster.

Builds (once, cached under ``--root``) a fleet of ``--bags`` bags of ``--minutes`` of random
driving of the loaded paper truck (``simulate normal_driving --duration``; the first
``--near-limit-bags`` with two near-limit curves each), plus a copy of one bag with its storage
cut in half (corrupt) and one without the steering topic. Then:

1. surveys the whole fleet with ``--workers`` (default 2) local workers: bags and
   truck-hours per wall-hour, the failures it reports;
2. surveys the first ``--scaling-bags`` bags with 1 and with 2 workers (fresh output each,
   cluster start-up and report included): the 2-worker speed-up and its efficiency
   T1 / (2 T2);
3. prints what 64 such workers would take for 1000 truck-hours at the measured per-worker
   rate (arithmetic, assuming the measured efficiency holds), and with a core per worker at
   the measured CPU cost.

The figures of steps 2 and 3 are printed as one block headed by the date, the commit, the
machine and its load; ``--write-docs docs/survey.md`` also puts that block into the file
between its ``<!-- bench_survey figures -->`` and ``<!-- end bench_survey figures -->`` lines
(what the docs quote is what the benchmark printed).

Run with ``nice -n 10 .venv/bin/python benchmarks/bench_survey.py`` (the machine is shared);
the load average before and after each measurement is printed with it.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from roll_predictor.bag.plan import load_parameters
from roll_predictor.bag.progress import Progress
from roll_predictor.survey import simfleet
from roll_predictor.survey.distribute import dask_client
from roll_predictor.survey.runner import survey


def build_fleet(root: Path, bags: int, minutes: float, near_limit_bags: int) -> Path:
    """Return the cached fleet under ``root/fleet`` (rebuilt when the plan differs)."""
    fleet, stamp = root / "fleet", root / "fleet.json"
    plan = {"bags": bags, "minutes": minutes, "near_limit_bags": near_limit_bags}
    if stamp.exists() and json.loads(stamp.read_text()) == plan:
        return fleet
    shutil.rmtree(fleet, ignore_errors=True)
    stamp.unlink(missing_ok=True)
    days = simfleet.fleet_plan(fleet, bags, 60.0 * minutes, near_limit_bags, near_limit=2)
    start = time.perf_counter()
    with dask_client(2) as client:
        paths = client.gather(client.map(simfleet.write_bag, days, pure=False))
    simfleet.corrupt_copy(paths[0], fleet / "broken" / "corrupt")
    simfleet.copy_without(paths[1], fleet / "broken" / "no_steering",
                          ["/vehicle/steering_angle"])
    print(f"built {bags} bags of {minutes:g} min in {time.perf_counter() - start:.0f} s")
    stamp.write_text(json.dumps(plan))
    return fleet


def load() -> str:
    """Return the 1-minute load average (the machine is shared)."""
    return f"{os.getloadavg()[0]:.1f}"


def timed_survey(inputs: list[Path], out: Path, workers: int) -> tuple[float, dict, list]:
    """Survey ``inputs`` into a fresh ``out``: wall time [s], fleet totals, results."""
    shutil.rmtree(out, ignore_errors=True)
    before = load()
    outcome = survey(inputs, load_parameters(), out, workers=workers,
                     progress=Progress(open(os.devnull, "w")))
    wall, results = outcome.wall_time, outcome.results
    busy = sum(r.get("wall_time", 0.0) for r in results)
    cpu = sum(r["cpu_time"] for r in results if "cpu_time" in r)
    print(f"  {workers} worker(s): {len(results)} bags in {wall:.1f} s (load average {before} "
          f"before, {load()} after); in bag tasks {busy / (workers * wall):.0%} of the "
          f"workers' time, CPU {cpu:.0f} s = {cpu / busy:.0%} of the task time (the rest: "
          "waiting for a core)")
    return wall, outcome.fleet, results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=Path("out/bench_survey"))
    parser.add_argument("--bags", type=int, default=40)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--near-limit-bags", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scaling-bags", type=int, default=6)
    parser.add_argument("--skip-fleet", action="store_true",
                        help="only the 1- and 2-worker scaling runs")
    parser.add_argument("--write-docs", type=Path, metavar="FILE.md",
                        help="put the figure block into FILE.md (docs/survey.md) too")
    args = parser.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    print(f"machine: {os.cpu_count()} cores, load average {load()}; nice "
          f"{os.nice(0)}")
    fleet = build_fleet(args.root, args.bags, args.minutes, args.near_limit_bags)

    if not args.skip_fleet:
        print(f"fleet survey ({args.bags} bags + 2 broken):")
        wall, fleet_summary, results = timed_survey([fleet], args.root / "out", args.workers)
        total = fleet_summary["totals"]
        hours = total["driving_time"] / 3600.0
        cpu = sum(r["cpu_time"] for r in results if "cpu_time" in r)
        print(f"  {total['bags_ok']} of {total['bags']} bags complete, {hours:.2f} truck-hours, "
              f"{total['distance'] / 1000:.0f} km; failed: "
              + "; ".join(f"{f['bag']} ({f['reason'][:60]})" for f in fleet_summary["failed"]))
        print(f"  {total['bags'] / (wall / 3600):.0f} bags per wall-hour, "
              f"{hours / (wall / 3600):.1f} truck-hours per wall-hour with {args.workers} "
              f"workers; worker CPU {cpu:.0f} s = {hours * 3600 / cpu:.1f} x real time per "
              "busy core")
        for rate in fleet_summary["rates"]:
            print(f"  {rate['name']}: {rate['events']} events, {rate['per_1000km']:.2f} per "
                  f"1000 km, {rate['per_hour']:.3f} per hour")
        print("  riskiest peak |LTR|: "
              + ", ".join(f"{e['ltr_peak']:.2f}" for e in fleet_summary["riskiest"][:5]))

    subset = sorted(p for p in (fleet).glob("truck*/day*"))[:args.scaling_bags]
    print(f"scaling over {len(subset)} bags:")
    before = load()
    t1, summary1, results1 = timed_survey(subset, args.root / "scale1", 1)
    t2, summary2, results2 = timed_survey(subset, args.root / "scale2", 2)
    hours = summary1["totals"]["driving_time"] / 3600.0
    assert summary2["totals"]["driving_time"] == summary1["totals"]["driving_time"]
    figures = scaling_figures(hours, len(subset), t1, t2, cpu_time(results1), cpu_time(results2),
                              f"{before} -> {load()}")
    print("\n".join(figures))
    if args.write_docs:
        write_docs(args.write_docs, figures)
        print(f"wrote the figures into {args.write_docs}")
    return 0


def cpu_time(results: list) -> float:
    """Worker CPU time [s] of a survey's bag tasks."""
    return sum(r["cpu_time"] for r in results if "cpu_time" in r)


def scaling_figures(hours: float, bags: int, t1: float, t2: float, cpu1: float, cpu2: float,
                    loads: str) -> list[str]:
    """Return the block of scaling and cluster figures (what docs/survey.md quotes)."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True, cwd=Path(__file__).resolve().parents[1]).stdout.strip()
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    efficiency = t1 / (2.0 * t2)
    per_worker = hours / (t1 / 3600.0)  # truck-hours per wall-hour of one worker
    per_core = hours / (cpu1 / 3600.0)  # truck-hours per CPU-hour
    need, need_core = 1000.0 / (64 * per_worker * efficiency), 1000.0 / (64 * per_core)
    return [
        f"bench_survey.py, {stamp}, commit {commit or '?'}, {os.cpu_count()} cores, load "
        f"average {loads}, nice {os.nice(0)}",
        f"  {bags} bags, {hours:.2f} truck-hours; 1 worker {t1:.1f} s wall, {cpu1:.0f} s CPU; "
        f"2 workers {t2:.1f} s wall, {cpu2:.0f} s CPU",
        f"  speed-up {t1 / t2:.2f}, efficiency T1/(2 T2) = {efficiency:.2f} "
        f"({'met' if efficiency >= 0.8 else 'NOT met'}: >= 0.8)",
        f"  per worker: {per_worker:.1f} truck-hours per wall-hour (1-worker run, cluster "
        f"start-up and report included)",
        f"  per busy core: {per_core:.1f} truck-hours per CPU-hour = {per_core:.1f} x real time",
        f"  64 workers, 1000 truck-hours: 1000 / (64 x {per_worker:.1f} x {efficiency:.2f}) = "
        f"{need:.2f} h at this machine's wall-clock rate and efficiency",
        f"  64 workers with a core each: 1000 / (64 x {per_core:.1f}) = {need_core:.2f} h",
    ]


BEGIN, END = "<!-- bench_survey figures -->", "<!-- end bench_survey figures -->"


def write_docs(path: Path, figures: list[str]) -> None:
    """Replace the figure block of ``path`` (between :data:`BEGIN` and :data:`END`)."""
    text = path.read_text(encoding="utf-8")
    block = f"{BEGIN}\n```text\n" + "\n".join(figures) + f"\n```\n{END}"
    new, count = re.subn(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, text,
                         flags=re.S)
    if count != 1:
        raise SystemExit(f"{path}: no single {BEGIN} ... {END} block to replace")
    path.write_text(new, encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
