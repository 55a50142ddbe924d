"""Benchmark of the online load (roll moment arm) estimation on the truth plant (prints tables).

    PYTHONPATH=. python benchmarks/bench_load_estimation.py [--seeds 4] [--straight-minutes 10]

For several seeds of the 60 s normal driving, in both directions (filter configured with the
unloaded preset on the loaded truck and the reverse): convergence time (after which h_s stays
within 10 % of the truth), h_s error at the end, roll RMSE over 20-60 s divided by that of the
correctly configured filter without load estimation, and CPU per step (the estimator alone, and
the whole pipeline including vehicle swaps and filter rebuilds, relative to the pipeline without
load estimation), and the longest single pipeline step with load estimation (wall time [ms], the
worst case a rebuild adds to one IMU callback) with the most filter steps a rebuild replayed in
one step. Then the drift and the standard-deviation change of h_s over a long straight.

``--family`` prints the mismatch family (:mod:`roll_predictor.plant.mismatch`: configured with
the preset, the plant off-nominal, a cab-mounted IMU, low-speed turns) with load estimation off
and on, per case the roll RMSE of each, of
the correctly configured filter and of the calibrated kinematic estimate, the ratios the
acceptance asks for (on / correct <= 1.5, on <= calibrated kinematic, cab cases <= 0.3 deg,
on / off), the RMSE with it on over the whole run ("whole": including the learning before the
errors count), what was learned (roll gradient per m/s² of a_y [deg/(m/s²)], h_s, K_phi), and a
summary of every criterion.

    PYTHONPATH=. python benchmarks/bench_load_estimation.py --family [--seeds 1] \
        [--groups parameter,cab,low_speed] [--presets paper_loaded,paper_unloaded]

``--drives BAG:PRESET[,BAG:PRESET...]`` replays recorded drives (e.g. ``roll-predictor simulate
normal_driving --duration 1800 --preset paper_loaded -o BAG``) through the fast path with the
shipped defaults and ``config/PRESET.yaml``, learning on and off alternately: per drive the
vehicle changes fed back, the filter rebuilds and the filter steps they replayed (against the live
steps), when the first change came, the range of the fed-back h_s, and the CPU time of the core
with learning on and off (bag decoding included, start-up and imports not) as real time per
core and as the ratio on / off.

    PYTHONPATH=. python benchmarks/bench_load_estimation.py --drives BAG:paper_loaded

``--learning-time`` drives the development trucks (both presets on the project's plant, the
CommonRoad medium truck) configured with ``--arm-factor`` (0.9) x their h_s over
``--duration`` (240 s) of normal driving and prints when the learned vehicle was first fed
back, from when its roll gradient stays within 5 % and within two of its standard deviations of
the truck's, from when its h_s stays within 5 %, and the fed gradient, h_s and K_phi over the
truck's at some instants with the posterior's relative h_s std.

    PYTHONPATH=. python benchmarks/bench_load_estimation.py --learning-time [--plants ours]

``--recording`` prints the structure of issue 14's recording: a cab-mounted IMU, three 90 deg
left turns at 5 m/s on R 13 m from rest, the roll gradient configured 2.2 × too stiff (the
issue: 0.85 configured against about 2 deg/(m/s²) seen), and the same with the right roll
stiffness; roll RMSE over the whole run and per turn, learning off and on, against the
calibrated kinematic estimate.

    PYTHONPATH=. python benchmarks/bench_load_estimation.py --recording
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path
from typing import Iterator

import numpy as np

from roll_predictor.bag.fast import replay_steps
from roll_predictor.bag.plan import load_parameters, make_plan
from roll_predictor.learning.roll_adaptation import make_learner, roll_gradient
from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import events, feed, run_core
from roll_predictor.pipeline import RollPipeline
from roll_predictor.plant import PlantConfig, simulate
from roll_predictor.plant.accuracy import LEARNING_OFF, case_accuracy, rmse_deg
from roll_predictor.plant.mismatch import (
    CAB_CASES,
    DRIVING,
    SETTLE,
    MismatchCase,
    family,
    off_nominal,
)
from roll_predictor.plant.scenarios import long_straight, low_speed_turns, random_normal_driving

DIRECTIONS = (("paper_loaded", "paper_unloaded"), ("paper_unloaded", "paper_loaded"))
CONFIG = Path(__file__).resolve().parent.parent / "config"


def convergence_time(t: np.ndarray, arm: np.ndarray, truth: float, tol: float = 0.1) -> float:
    """First time [s] after which |h_s / truth - 1| <= tol for good (inf if never)."""
    bad = np.flatnonzero(~(np.abs(arm / truth - 1.0) <= tol))
    if bad.size == 0:
        return float(t[0])
    return math.inf if bad[-1] + 1 >= t.size else float(t[bad[-1] + 1])


def roll_rmse(run: dict[str, np.ndarray], since: float = 20.0) -> float:
    """Roll-angle RMSE [deg] from ``since`` [s] on."""
    late = run["t"] >= since
    return rmse_deg(run["phi"][late], run["truth_roll"][late])


def estimator_cost(result, config: LoadEstimationConfig, vehicle) -> float:
    """Median CPU [us] of one ``update`` of the learner alone over a run."""
    est = make_learner(config, vehicle)
    imu = result.imu
    costs = []
    for i in range(1, imu["t"].size):
        t0 = time.perf_counter()
        est.update(imu["t"][i] - imu["t"][i - 1], imu["gyro_x"][i], imu["acc_y"][i],
                   imu["gyro_z"][i], 20.0)
        costs.append(time.perf_counter() - t0)
    return 1e6 * float(np.median(costs))


def step_peak(result, config: LoadEstimationConfig, vehicle) -> tuple[float, int]:
    """Longest pipeline step [ms] (wall time) and most rebuild steps replayed in one step."""
    pipeline = RollPipeline(vehicle, load_estimation=config)
    worst, replayed = 0.0, 0
    for t, name, value in events(result):
        t0 = time.perf_counter()
        feed(pipeline, t, name, value)
        worst = max(worst, time.perf_counter() - t0)
        replayed = max(replayed, pipeline.adaptation.replayed)
    return 1e3 * worst, replayed


def compare(seeds: int) -> None:
    """Print the learner's table on normal driving, both directions."""
    print(f"normal driving (60 s), seeds 0..{seeds - 1}; conv = time after which h_s stays "
          "within 10 %; ratio = roll RMSE 20-60 s / correctly configured filter")
    print(f"{'truth':15s} {'conv s (max)':>12s} {'conv s (med)':>12s} "
          f"{'|err| end %':>11s} {'ratio med':>9s} {'ratio max':>9s} {'n<=1.5x':>7s} "
          f"{'est us':>6s} {'pipe +%':>7s} {'step max ms':>11s} {'replay max':>10s}")
    config = LoadEstimationConfig(enabled=True)
    for truth, configured in DIRECTIONS:
        rows = [one_run(config, truth, configured, seed) for seed in range(seeds)]
        conv, err, ratio, cost, extra, peak, replayed = (np.array(c) for c in zip(*rows))
        print(f"{truth:15s} {conv.max():12.1f} {np.median(conv):12.1f} "
              f"{100 * err.max():11.1f} {np.median(ratio):9.2f} {ratio.max():9.2f} "
              f"{int(np.sum(ratio <= 1.5)):3d}/{seeds:<3d} {np.median(cost):6.1f} "
              f"{100 * np.median(extra):7.0f} {peak.max():11.1f} {replayed.max():10d}")


def one_run(config: LoadEstimationConfig, truth: str, configured: str, seed: int) -> tuple:
    """Convergence, error, RMSE ratio, costs, longest step and most replayed steps of one run.

    Convergence [s], final relative error, RMSE ratio, estimator cost [us], pipeline extra,
    longest pipeline step [ms] and most rebuild steps replayed in one step.
    """
    result = simulate("normal_driving", PRESETS[truth], seed=seed)
    t0 = time.perf_counter()
    run = run_core(result, PRESETS[configured], load_estimation_config=config)
    t1 = time.perf_counter()
    reference = run_core(result, PRESETS[truth], load_estimation_config=LEARNING_OFF)
    t2 = time.perf_counter()
    h_true = PRESETS[truth].roll_moment_arm
    return (convergence_time(run["t"], run["roll_moment_arm"], h_true),
            abs(run["roll_moment_arm"][-1] / h_true - 1.0),
            roll_rmse(run) / roll_rmse(reference),
            estimator_cost(result, config, PRESETS[configured]),
            (t1 - t0) / (t2 - t1) - 1.0,
            *step_peak(result, config, PRESETS[configured]))


def straight_drift(minutes: float) -> None:
    """Print drift and standard-deviation change of h_s over a long straight."""
    result = simulate(long_straight(60.0 * minutes), PRESETS["paper_loaded"], seed=0)
    print(f"\n{minutes:.0f} min straight at 80 km/h (loaded truck)")
    config = LoadEstimationConfig(enabled=True)
    for configured in ("paper_unloaded", "paper_loaded"):
        run = run_core(result, PRESETS[configured], load_estimation_config=config)
        a = run["active"]
        arm, std = run["roll_moment_arm"][a], run["roll_moment_arm_std"][a]
        print(f"configured {configured:15s} drift {np.ptp(arm) * 1e3:.3f} mm, "
              f"std {std[0] * 1e3:.1f} -> {std[-1] * 1e3:.1f} mm, max warning level "
              f"{run['level'].max()}")


#: Acceptance of the mismatch family: on / correct, cab cases' absolute RMSE [deg], and the
#: correctly configured cases' allowed degradation (on / off).
MAX_RATIO, MAX_CAB, MAX_NOMINAL = 1.5, 0.3, 1.10


def family_rows(preset: str, groups: tuple[str, ...], seed: int, learned: bool,
                only: tuple[str, ...] = (), with_off: bool = True) -> Iterator[dict]:
    """Per case of the family (and, with the parameter group, the nominal case): RMSE off / on.

    One simulation and one correctly configured run per case, shared by all configurations;
    ``learned``: one more run for the learned vehicle at the end (else nan);
    ``only``: the cases whose names contain one of these (all if empty); ``with_off``: also
    the run with load estimation off (else its RMSE is nan; with the plant the configured
    vehicle it is the correctly configured run anyway).
    """
    vehicle = PRESETS[preset]
    nominal = [MismatchCase("nominal", "nominal", vehicle, DRIVING, since=SETTLE)]
    cases = [case for case in (*(nominal if "parameter" in groups else []),
                               *family(vehicle, groups))
             if not only or any(name in case.name or name == f"{case.name}$" for name in only)]
    for case in cases:
        result = simulate(case.scenario, case.plant, seed=seed, cab=case.cab)
        correct = run_core(result, case.plant, load_estimation_config=LEARNING_OFF)
        off = (correct if case.plant == vehicle  # the same run: nothing to learn
               else run_core(result, vehicle, load_estimation_config=LEARNING_OFF)
               if with_off else None)
        row = {"preset": preset, "case": case, "off": {"filter": math.nan} if off is None else
               case_accuracy(case, vehicle, seed, result=result, correct=correct, run=off)}
        whole = dataclasses.replace(case, since=0.0)
        config = LoadEstimationConfig(enabled=True)
        run = run_core(result, vehicle, load_estimation_config=config)
        row["on"] = on = case_accuracy(case, vehicle, seed, result=result, correct=correct,
                                       run=run)
        on.update(whole=case_accuracy(whole, vehicle, seed, result=result, correct=correct,
                                      run=run)["filter"],
                  gradient=math.nan, h_s=math.nan, K_phi=math.nan)
        if learned:
            pipeline = RollPipeline(vehicle, load_estimation=config)
            for t, name, value in events(result):
                feed(pipeline, t, name, value)
            end = pipeline.load.vehicle()
            on.update(gradient=math.degrees(roll_gradient(end)), h_s=end.roll_moment_arm,
                      K_phi=end.roll_stiffness)
        yield row


def print_family(seed: int, groups: tuple[str, ...], presets: tuple[str, ...], learned: bool,
                 only: tuple[str, ...] = (), with_off: bool = True) -> None:
    """Print the family table and the acceptance summary."""
    print(f"mismatch family, seed {seed}; roll RMSE [deg] from 30 s on (parameter, cab and "
          "nominal cases, normal driving), whole run (low speed); against the IMU body's roll")
    print(f"{'preset':15s} {'case':28s} {'off':>6s} {'on':>6s} {'correct':>7s} "
          f"{'cal.kin':>7s} {'on/corr':>7s} {'on/kin':>6s} {'on/off':>6s} {'whole':>6s} "
          f"{'grad':>5s} "
          f"{'true':>5s} {'h_s':>5s} {'K_phi':>7s}")
    failures: list[str] = []
    for preset in presets:
        for row in family_rows(preset, groups, seed, learned, only, with_off):
            case, off, on = row["case"], row["off"], row["on"]
            true = math.degrees(roll_gradient(case.plant))
            ratio = on["filter"] / on["correct"]
            kin = on["filter"] / on["calibrated_kinematic"]
            print(f"{preset:15s} {case.name:28s} {off['filter']:6.3f} "
                  f"{on['filter']:6.3f} {on['correct']:7.3f} "
                  f"{on['calibrated_kinematic']:7.3f} {ratio:7.2f} {kin:6.2f} "
                  f"{on['filter'] / off['filter']:6.2f} {on['whole']:6.3f} "
                  f"{on['gradient']:5.2f} {true:5.2f} "
                  f"{on['h_s']:5.3f} {on['K_phi']:7.0f}", flush=True)
            failures += _failures(f"{preset} {case.name}", case.group, on, off)
    print(f"\nacceptance: on/correct <= {MAX_RATIO}, on <= calibrated kinematic, cab cases <= "
          f"{MAX_CAB} deg, nominal on/off <= {MAX_NOMINAL}: "
          + ("all met" if not failures else f"{len(failures)} not met"))
    for line in failures:
        print("  not met: " + line)


def _failures(label: str, group: str, on: dict, off: dict) -> list[str]:
    out = []
    if group == "nominal":
        if on["filter"] > MAX_NOMINAL * off["filter"]:
            out.append(f"{label}: on/off {on['filter'] / off['filter']:.2f}")
        return out
    if on["filter"] > MAX_RATIO * on["correct"]:
        out.append(f"{label}: on/correct {on['filter'] / on['correct']:.2f}")
    if on["filter"] > on["calibrated_kinematic"]:
        out.append(f"{label}: on/kin {on['filter'] / on['calibrated_kinematic']:.2f}")
    if group == "cab" and on["filter"] > MAX_CAB:
        out.append(f"{label}: {on['filter']:.3f} deg > {MAX_CAB}")
    return out


def drive_run(bag: str, preset: str, learning: bool) -> dict:
    """Replay ``bag`` through the fast path (defaults and ``config/<preset>.yaml``).

    Returns the CPU time [s], the steps, the vehicle changes with their times [s from the
    start] and h_s [m], the rebuilds and the filter steps they replayed.
    """
    start = time.process_time()
    flat = load_parameters([CONFIG / f"{preset}.yaml"])
    flat["load_estimation.enabled"] = learning
    plan = make_plan(bag, flat)
    pipeline, steps = replay_steps(plan)
    adaptation = pipeline.adaptation
    vehicle, rebuild, t0 = pipeline.vehicle, None, math.nan
    out = {"steps": 0, "changes": [], "rebuilds": 0, "replayed": 0}
    for step, _ in steps:
        t0 = step.t if math.isnan(t0) else t0
        out["steps"] += 1
        out["replayed"] += adaptation.replayed
        if pipeline.vehicle is not vehicle:
            vehicle = pipeline.vehicle
            out["changes"].append((step.t - t0, vehicle.roll_moment_arm))
        if adaptation.rebuild is not None and adaptation.rebuild is not rebuild:
            out["rebuilds"] += 1
        rebuild = adaptation.rebuild
    out["cpu"], out["duration"] = time.process_time() - start, plan.info.duration
    return out


def print_drives(drives: list[tuple[str, str]]) -> None:
    """Print vehicle changes, rebuilds and CPU of each drive, learning on and off."""
    print("recorded drives, fast path, shipped defaults with config/<preset>.yaml; CPU time of "
          "the core (bag decoding included)")
    print(f"{'preset':15s} {'bag [s]':>7s} {'steps':>6s} {'changes':>7s} {'rebuilds':>8s} "
          f"{'replayed':>8s} {'first [s]':>9s} {'h_s fed [m]':>11s} {'on x rt':>7s} "
          f"{'off x rt':>8s} {'on/off':>6s}")
    for bag, preset in drives:
        on, off = drive_run(bag, preset, True), drive_run(bag, preset, False)
        arms = [arm for _, arm in on["changes"]]
        first = on["changes"][0][0] if on["changes"] else math.nan
        fed = f"{min(arms):.3f}-{max(arms):.3f}" if arms else "configured"
        print(f"{preset:15s} {on['duration']:7.0f} {on['steps']:6d} {len(arms):7d} "
              f"{on['rebuilds']:8d} {on['replayed']:8d} {first:9.1f} {fed:>11s} "
              f"{on['duration'] / on['cpu']:7.1f} {off['duration'] / off['cpu']:8.1f} "
              f"{on['cpu'] / off['cpu']:6.2f}", flush=True)


def learning_trucks(plants: tuple[str, ...]) -> Iterator[tuple[str, object, object]]:
    """``(name, vehicle, plant config)`` of the development trucks on ``plants``.

    ``ours``: both presets on the project's plant; ``commonroad``: the CommonRoad medium truck,
    its vehicle the equivalent linear parameters it is configured with.
    """
    for plant in plants:
        if plant == "ours":
            for preset in PRESETS:
                yield preset, PRESETS[preset], PlantConfig()
        else:
            from roll_predictor.plant.commonroad import CommonRoadConfig, commonroad_vehicle

            yield "commonroad", commonroad_vehicle(), CommonRoadConfig()


def settle_time(t: np.ndarray, ok: np.ndarray) -> float:
    """First time [s] from which ``ok`` holds to the end (inf if it does not at the end)."""
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return float(t[0])
    return math.inf if bad[-1] + 1 >= t.size else float(t[bad[-1] + 1])


def learning_run(truth, plant_config, factor: float, duration: float, seed: int) -> dict:
    """Return the pipeline's learned vehicle on a truck configured with ``factor`` x its h_s.

    Normal driving of ``duration`` [s]; every 0.1 s the fed-back vehicle's roll gradient, h_s
    and K_phi over the truth's, the learner's posterior log-gradient std and h_s std.
    """
    configured = off_nominal(truth, "roll_moment_arm", factor)
    result = simulate(random_normal_driving(duration, seed=seed), truth, config=plant_config,
                      seed=seed)
    pipeline = RollPipeline(configured, load_estimation=LoadEstimationConfig())
    learner, rows, due = pipeline.adaptation.learner, [], 0.0
    for t, name, value in events(result):
        feed(pipeline, t, name, value)
        if t >= due:
            due += 0.1
            fed = pipeline.vehicle
            rows.append((t, roll_gradient(fed) / roll_gradient(truth),
                         learner.log_gradient_std,
                         fed.roll_moment_arm / truth.roll_moment_arm,
                         fed.roll_stiffness / truth.roll_stiffness,
                         learner.roll_moment_arm_std / learner.roll_moment_arm))
    return dict(zip(("t", "gradient", "gradient_std", "h_s", "K_phi", "h_s_std"),
                    np.array(rows).T))


def print_learning_time(plants: tuple[str, ...], factor: float, duration: float,
                        seed: int) -> None:
    """Print how fast the learner corrects a truck configured with ``factor`` x its h_s."""
    print(f"learning time, configured h_s x{factor:.2f} of the truck's, normal driving "
          f"{duration:.0f} s, seed {seed}; fed vehicle over the truth (its linear parameters); "
          "times from which it holds to the end [s]")
    print(f"{'truck':15s} {'first':>6s} {'G 5%':>6s} {'G 2sd':>6s} {'h_s 5%':>6s} | at "
          "20/30/60/120 s and the end: fed G, h_s, K_phi / truth (h_s posterior sd, rel.)")
    for name, truth, plant_config in learning_trucks(plants):
        run = learning_run(truth, plant_config, factor, duration, seed)
        t, error = run["t"], np.abs(np.log(run["gradient"]))
        moved = np.flatnonzero(run["gradient"] != run["gradient"][0])
        first = float(t[moved[0]]) if moved.size else math.inf
        cells = []
        for at in (20.0, 30.0, 60.0, 120.0, t[-1]):
            if at <= t[-1]:
                i = min(int(np.searchsorted(t, at)), t.size - 1)
                cells.append(f"{run['gradient'][i]:.3f} {run['h_s'][i]:.3f} "
                             f"{run['K_phi'][i]:.3f} ({run['h_s_std'][i]:.2f})")
        print(f"{name:15s} {first:6.1f} {settle_time(t, error <= 0.05):6.1f} "
              f"{settle_time(t, error <= 2.0 * run['gradient_std']):6.1f} "
              f"{settle_time(t, np.abs(np.log(run['h_s'])) <= 0.05):6.1f} | "
              + " | ".join(cells), flush=True)


#: Roll stiffness factors of ``--recording``: the configured truck too stiff, and right.
RECORDING_STIFFNESS = (2.2, 1.0)


def print_recording(seed: int) -> None:
    """Print ``--recording``: whole-run and per-turn roll RMSE [deg], learning off and on."""
    plant = PRESETS["paper_loaded"]
    scenario = low_speed_turns(5.0, 13.0, turns=3)
    print(f"\nissue 14's recording: cab IMU, {scenario.name} x3, paper_loaded plant, seed {seed}; "
          "roll RMSE [deg] against the IMU body's roll, per 10 s window from the first turn")
    for cab_name, cab in CAB_CASES[:2]:
        result = simulate(scenario, plant, seed=seed, cab=cab)
        truth = result.truth
        for factor in RECORDING_STIFFNESS:
            configured = off_nominal(plant, "roll_stiffness", factor)
            case = MismatchCase("cab", "recording", plant, scenario, cab)
            for config in (LEARNING_OFF, LoadEstimationConfig()):
                run = run_core(result, configured, load_estimation_config=config)
                whole = case_accuracy(case, configured, seed, result=result, run=run)
                body = np.interp(run["t"], truth["t"], truth["roll"] + truth["cab_roll"])
                windows = " ".join(
                    f"{rmse_deg(run['phi'][m], body[m]):5.2f}" for m in (
                        (run["t"] >= a) & (run["t"] < a + 10.0) & run["active"]
                        for a in (10.0, 20.0, 30.0)))
                print(f"{cab_name:16s} K_phi x{factor:<4.1f} (gradient "
                      f"{math.degrees(roll_gradient(configured)):.2f} deg/(m/s^2)) learning "
                      f"{'on ' if config.enabled else 'off'}: whole {whole['filter']:5.2f} "
                      f"[10-20 s, 20-30 s, 30-40 s: {windows}]  cal.kin "
                      f"{whole['calibrated_kinematic']:5.2f}", flush=True)


def main() -> None:
    """Parse arguments and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--straight-minutes", type=float, default=10.0)
    parser.add_argument("--family", action="store_true",
                        help="print the mismatch family with load estimation instead")
    parser.add_argument("--groups", default="parameter,cab,low_speed")
    parser.add_argument("--presets", default=",".join(PRESETS))
    parser.add_argument("--seed", type=int, default=0, help="seed of --family")
    parser.add_argument("--cases", default="",
                        help="--family: only cases whose names contain one of these (comma-sep.; "
                             "NAME$: that case only)")
    parser.add_argument("--no-off", action="store_true",
                        help="--family: skip the runs with load estimation off (column nan)")
    parser.add_argument("--learned", action="store_true",
                        help="--family: also the learned roll gradient, h_s, K_phi (slower)")
    parser.add_argument("--drives", default="",
                        help="BAG:PRESET[,BAG:PRESET...]: vehicle changes, rebuilds and CPU of "
                             "recorded drives, learning on and off, instead")
    parser.add_argument("--recording", action="store_true",
                        help="print the structure of issue 14's recording instead")
    parser.add_argument("--learning-time", action="store_true",
                        help="how fast the learner corrects a truck configured with "
                             "--arm-factor x its h_s (both plants), instead")
    parser.add_argument("--arm-factor", type=float, default=0.9,
                        help="--learning-time: configured h_s over the truck's")
    parser.add_argument("--duration", type=float, default=240.0,
                        help="--learning-time: seconds of normal driving")
    parser.add_argument("--plants", default="ours,commonroad",
                        help="--learning-time: ours, commonroad or both (comma-separated)")
    args = parser.parse_args()
    if args.learning_time:
        print_learning_time(tuple(args.plants.split(",")), args.arm_factor, args.duration,
                            args.seed)
        return
    if args.recording:
        print_recording(args.seed)
        return
    if args.drives:
        print_drives([tuple(item.rsplit(":", 1)) for item in args.drives.split(",")])
        return
    if args.family:
        print_family(args.seed, tuple(args.groups.split(",")), tuple(args.presets.split(",")),
                     args.learned,
                     tuple(n for n in args.cases.split(",") if n), not args.no_off)
        return
    compare(args.seeds)
    straight_drift(args.straight_minutes)


if __name__ == "__main__":
    main()
