"""A simulated fleet through ``survey``: unjustified criticals per 1000 km and critical leads.

    PYTHONPATH=. python benchmarks/bench_fleet.py [--plant ours|commonroad|both]
        [--bags 3] [--minutes 10] [--near-limit 2] [--no-sweeps] [--root out/fleet]

Per truck (paper_loaded and paper_unloaded on the project's plant, the CommonRoad medium truck
on its plant): ``--bags`` bags of ``--minutes`` of ``simulate normal_driving``, every second
one with ``--near-limit`` near-limit curves (80-100 % of the configured truck's linear lift
lateral acceleration; a bag ends where its truck rolls over), plus every run of the severity sweeps
(:mod:`roll_predictor.plant.sweeps`), written as rosbag2 and surveyed by
:func:`roll_predictor.survey.runner.survey` with the truck's configuration as a user gives it
(``config/paper_*.yaml``, ``config/commonroad_medium_truck.yaml``). For each critical warning
event the survey reports, at its onset ``t``: *justified by the plant's future* if the plant's
|LTR| reaches ``prediction.ltr_limit`` within ``warning.critical_time`` after ``t``; *justified
by the held plant* if the plant forked at ``t`` with the steering held crosses within
``critical_time``. Prints the criticals that neither justifies per 1000 km of normal driving
(target below 0.1) and those of the sweep runs (a count: they are a few hundred metres each),
and, on the runs whose |LTR| reaches the limit, the critical lead (limit time minus the first
critical onset before it).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from roll_predictor.bag.io import write_simulation
from roll_predictor.bag.plan import load_parameters
from roll_predictor.plant import simulate
from roll_predictor.plant.kinds import PLANT_NAMES, default_config, plant_vehicles
from roll_predictor.plant.oracle import HeldSteerOracle
from roll_predictor.plant.scenarios import random_normal_driving
from roll_predictor.plant.sweeps import SWEEP_NAMES, sweep
from roll_predictor.prediction.horizon import PredictionConfig
from roll_predictor.prediction.warning import WarningConfig
from roll_predictor.survey.runner import survey

REPO = Path(__file__).resolve().parents[1]
#: The configuration file a user gives ``survey`` for each truck.
CONFIGS = {"paper_loaded": "config/paper_loaded.yaml",
           "paper_unloaded": "config/paper_unloaded.yaml",
           "commonroad_medium_truck": "config/commonroad_medium_truck.yaml"}


def runs_of(plant: str, name: str, bags: int, minutes: float, near_limit: int,
            sweeps: bool) -> list[tuple[str, object]]:
    """``(label, scenario)`` of one truck's fleet."""
    out = [(f"day{k:02d}", random_normal_driving(60.0 * minutes, seed=100 + k,
                                                 near_limit=near_limit if k % 2 else 0))
           for k in range(bags)]
    if sweeps:
        vehicle, config = plant_vehicles(plant)[name], default_config(plant)
        for sweep_name in SWEEP_NAMES:
            out += [(run.label, run.scenario()) for run in sweep(sweep_name, vehicle, config)]
    return out


def justified(result, scenario, vehicle, config, onset: float, pcfg: PredictionConfig,
              wcfg: WarningConfig) -> tuple[bool, bool]:
    """Whether the plant's future and the held plant justify a critical at ``onset`` [s]."""
    tr = result.truth
    ahead = (tr["t"] >= onset) & (tr["t"] <= onset + wcfg.critical_time)
    future = bool(np.any(np.abs(tr["ltr"][ahead]) >= pcfg.ltr_limit))
    oracle = HeldSteerOracle(scenario, vehicle, config, horizon=wcfg.critical_time,
                             limit=pcfg.ltr_limit)
    fork = oracle.forks(result, np.array([onset]))[0]
    return future, fork.time_to_rollover is not None


def truck_fleet(plant: str, name: str, args: argparse.Namespace) -> dict:
    """Simulate, write and survey one truck's fleet; judge its criticals."""
    vehicle, config = plant_vehicles(plant)[name], default_config(plant)
    root = Path(args.root) / f"{plant}_{name}"
    pcfg, wcfg = PredictionConfig(), WarningConfig()
    results, scenarios = {}, {}
    t0 = time.perf_counter()
    for label, scenario in runs_of(plant, name, args.bags, args.minutes, args.near_limit,
                                   not args.no_sweeps):
        result = simulate(scenario, vehicle, seed=int(label[3:]) if label.startswith("day")
                          else 0, config=config)
        path = root / "bags" / label
        if not path.exists():
            write_simulation(result, path)
        results[label], scenarios[label] = result, scenario
    print(f"  {plant} {name}: {len(results)} bags simulated in {time.perf_counter() - t0:.0f} s",
          flush=True)
    flat = load_parameters([REPO / "config" / "roll_predictor.yaml", REPO / CONFIGS[name]])
    outcome = survey([root / "bags"], flat, root / "survey", workers=args.workers)
    km = sum(float(r.truth["distance"][-1]) for label, r in results.items()
             if label.startswith("day")) / 1000.0
    unjustified, criticals, leads, not_led = [], 0, [], []
    for bag in outcome.results:
        label = Path(bag["bag"]).name
        result, scenario = results[label], scenarios[label]
        onsets = [e["start"] for e in bag.get("events", []) if e["level"] >= 2]
        criticals += len(onsets)
        for onset in onsets:
            future, held = justified(result, scenario, vehicle, config, onset, pcfg, wcfg)
            if not (future or held):
                unjustified.append((label, onset))
        tr = result.truth
        hit = np.flatnonzero(np.abs(tr["ltr"]) >= pcfg.ltr_limit)
        if hit.size:
            t_limit = float(tr["t"][hit[0]])
            before = [o for o in onsets if o <= t_limit]
            (leads if before else not_led).append(
                (label, t_limit - min(before)) if before else label)
    return {"plant": plant, "truck": name, "km": km, "criticals": criticals,
            "unjustified": unjustified, "leads": leads, "not_led": not_led,
            "wall": time.perf_counter() - t0}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", choices=PLANT_NAMES + ("both",), default="both")
    parser.add_argument("--bags", type=int, default=3)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--near-limit", type=int, default=2)
    parser.add_argument("--no-sweeps", action="store_true")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--root", default="out/fleet")
    args = parser.parse_args(argv)
    plants = PLANT_NAMES if args.plant == "both" else (args.plant,)
    print(f"== simulated fleet through survey (load average {os.getloadavg()[0]:.1f})")
    total_km, total_bad = 0.0, 0
    for plant in plants:
        for name in plant_vehicles(plant):
            f = truck_fleet(plant, name, args)
            driving = [u for u in f["unjustified"] if u[0].startswith("day")]
            manoeuvres = [u for u in f["unjustified"] if not u[0].startswith("day")]
            total_km += f["km"]
            total_bad += len(driving)
            leads = np.array([lead for _, lead in f["leads"]])
            dist = (f"median {np.median(leads):.2f} s, min {leads.min():.2f} s, max "
                    f"{leads.max():.2f} s over {leads.size} runs" if leads.size else "no runs")
            print(f"  {plant} {name}: normal driving {f['km']:.0f} km, {len(driving)} "
                  f"unjustified criticals ({1000.0 * len(driving) / f['km']:.2f} per 1000 km); "
                  f"{f['criticals']} criticals in all, unjustified on the sweep runs: "
                  f"{len(manoeuvres)} ("
                  + " ".join(f"{label}@{t:.2f}s" for label, t in manoeuvres) + "); critical "
                  f"lead on runs reaching the limit: {dist}; reaching it without a critical "
                  f"before: {', '.join(f['not_led']) or 'none'} ({f['wall']:.0f} s)", flush=True)
            for label, lead in f["leads"]:
                print(f"    {label}: lead {lead:.2f} s")
    rate = 1000.0 * total_bad / total_km if total_km else math.nan
    print(f"== fleet, normal driving: {total_km:.0f} km, {total_bad} unjustified criticals, "
          f"{rate:.2f} per 1000 km (target below 0.1); load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
