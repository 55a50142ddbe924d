"""Benchmark of the online load (roll moment arm) estimation on the truth plant (prints tables).

    PYTHONPATH=. python benchmarks/bench_load_estimation.py [--seeds 4] [--straight-minutes 10]

For each method (``load_estimation.method``) and several seeds of the 60 s normal driving, in
both directions (filter configured with the unloaded preset on the loaded truck and the
reverse): convergence time (after which h_s stays within 10 % of the truth), h_s error at the
end, roll RMSE over 20-60 s divided by that of the correctly configured filter without load
estimation, and CPU per step (the estimator alone, and the whole pipeline including vehicle
swaps and filter rebuilds, relative to the pipeline without load estimation), and the
longest single pipeline step with load estimation (wall time [ms], the worst case a rebuild
adds to one IMU callback) with the most filter steps a rebuild replayed in one step. Then the
drift and the standard-deviation change of h_s over a long straight. ``--family`` prints the
mismatch family of ``bench_estimator.py`` with each method's load estimation enabled.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from roll_predictor.accuracy import rmse_deg
from roll_predictor.load_estimation import METHODS, LoadEstimationConfig, make_estimator
from roll_predictor.offline import events, feed, run_core
from roll_predictor.pipeline import RollPipeline
from roll_predictor.plant import simulate
from roll_predictor.plant.scenarios import long_straight
from roll_predictor.vehicle import PRESETS

DIRECTIONS = (("paper_loaded", "paper_unloaded"), ("paper_unloaded", "paper_loaded"))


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
    """Median CPU [us] of one ``update`` of the estimator alone over a run."""
    est = make_estimator(config, vehicle)
    imu = result.imu
    costs = []
    for i in range(1, imu["t"].size):
        t0 = time.perf_counter()
        est.update(imu["t"][i] - imu["t"][i - 1], imu["gyro_x"][i], imu["acc_y"][i], 20.0)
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
        replayed = max(replayed, getattr(pipeline, "rebuild_replayed", 0))
    return 1e3 * worst, replayed


def compare(seeds: int) -> None:
    """Print the method comparison table on normal driving."""
    print(f"normal driving (60 s), seeds 0..{seeds - 1}; conv = time after which h_s stays "
          "within 10 %; ratio = roll RMSE 20-60 s / correctly configured filter")
    print(f"{'method':6s} {'truth':15s} {'conv s (max)':>12s} {'conv s (med)':>12s} "
          f"{'|err| end %':>11s} {'ratio med':>9s} {'ratio max':>9s} {'n<=1.5x':>7s} "
          f"{'est us':>6s} {'pipe +%':>7s} {'step max ms':>11s} {'replay max':>10s}")
    for method in METHODS:
        config = LoadEstimationConfig(enabled=True, method=method)
        for truth, configured in DIRECTIONS:
            rows = [one_run(config, truth, configured, seed) for seed in range(seeds)]
            conv, err, ratio, cost, extra, peak, replayed = (np.array(c) for c in zip(*rows))
            print(f"{method:6s} {truth:15s} {conv.max():12.1f} {np.median(conv):12.1f} "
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
    reference = run_core(result, PRESETS[truth])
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
    for method in METHODS:
        config = LoadEstimationConfig(enabled=True, method=method)
        for configured in ("paper_unloaded", "paper_loaded"):
            run = run_core(result, PRESETS[configured], load_estimation_config=config)
            a = run["active"]
            arm, std = run["roll_moment_arm"][a], run["roll_moment_arm_std"][a]
            print(f"{method:6s} configured {configured:15s} drift {np.ptp(arm) * 1e3:.3f} mm, "
                  f"std {std[0] * 1e3:.1f} -> {std[-1] * 1e3:.1f} mm, max warning level "
                  f"{run['level'].max()}")


def main() -> None:
    """Parse arguments and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--straight-minutes", type=float, default=10.0)
    parser.add_argument("--family", action="store_true",
                        help="print the mismatch family with load estimation instead")
    parser.add_argument("--groups", default="parameter,cab,low_speed")
    args = parser.parse_args()
    if args.family:
        from bench_estimator import family_table
        for method in METHODS:
            family_table(args.seeds, tuple(args.groups.split(",")), f"load estimation {method}",
                         load_estimation_config=LoadEstimationConfig(enabled=True,
                                                                     method=method))
        return
    compare(args.seeds)
    straight_drift(args.straight_minutes)


if __name__ == "__main__":
    main()
