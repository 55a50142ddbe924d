"""Benchmark of the rollover prediction and warnings on the truth plant (prints figures).

    PYTHONPATH=. python benchmarks/bench_prediction.py [--soak-minutes 30]

Figures: median cost of one horizon prediction with covariance; false warnings per hour on
randomised normal driving (both presets); warning lead times over a sweep of fishhook
amplitudes (loaded and unloaded, with and without the friction cap) against a reactive
baseline (warn when the current estimated |LTR| >= 0.9); RMSE of the 1 s-ahead predicted LTR
against the plant's realised LTR.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from roll_predictor.offline import AHEAD, first_time, lead_times, run_core
from roll_predictor.plant import fishhook, random_normal_driving, simulate, smallest_lift_amplitude
from roll_predictor.prediction import PredictionConfig, Predictor
from roll_predictor.vehicle import PRESETS
from roll_predictor.warning import runs

LIMIT = 0.9
FRICTION = ("none", "brush")


def timing(repeats: int = 5000) -> None:
    """Median and 99th percentile of one prediction (warm cache) and one cache miss."""
    predictor = Predictor(PRESETS["paper_loaded"])
    x, p = np.array([0.01, 0.1, 0.02, 0.03]), np.diag([1e-4, 1e-4, 1e-3, 1e-4])
    predictor.predict(x, p, 22.2, 0.05)
    costs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        predictor.predict(x, p, 22.2, 0.05, 0.01)
        costs.append(time.perf_counter() - t0)
    miss = []
    for speed in np.arange(10.0, 30.0, 2.0):
        t0 = time.perf_counter()
        predictor.horizon_model(speed)
        miss.append(time.perf_counter() - t0)
    costs_us = 1e6 * np.array(costs)
    print(f"one prediction ({predictor.config.n_steps} steps, covariance): median "
          f"{np.median(costs_us):.1f} us, p99 {np.percentile(costs_us, 99):.1f} us; "
          f"new speed bin: median {1e3 * np.median(miss):.2f} ms")


def reactive(run: dict[str, np.ndarray]) -> np.ndarray:
    """Reactive baseline: warning whenever the current estimated |LTR| >= the limit."""
    return np.nan_to_num(np.abs(run["ltr"])) >= LIMIT


def soak(minutes: float, seed: int = 7) -> None:
    """Print the false warnings per hour on randomised normal driving."""
    scenario = random_normal_driving(60.0 * minutes, seed=seed)
    for name, vehicle in PRESETS.items():
        t0 = time.perf_counter()
        print(f"  soak {name}: simulating {minutes:.0f} min ...", flush=True)
        result = simulate(scenario, vehicle, seed=seed)
        print(f"  soak {name}: running the core ({time.perf_counter() - t0:.0f} s so far) ...",
              flush=True)
        for friction in FRICTION:
            run = run_core(result, vehicle, prediction_config=PredictionConfig(friction=friction))
            hours = (run["t"][-1] - run["t"][0]) / 3600.0
            caution = len(runs(run["level"] >= 1))
            critical = len(runs(run["level"] >= 2))
            base = len(runs(reactive(run)))
            print(f"  soak {name} friction={friction}: {hours * 60:.1f} min, truth max |LTR| "
                  f"{np.max(np.abs(run['truth_ltr'])):.2f}, est max |LTR| "
                  f"{np.nanmax(np.abs(run['ltr'])):.2f}; warnings/h caution "
                  f"{caution / hours:.2f}, critical {critical / hours:.2f}; reactive "
                  f"{base / hours:.2f}  ({time.perf_counter() - t0:.0f} s)", flush=True)


def lead_row(vehicle_name: str, amplitude: float, speed: float) -> None:
    """One fishhook: truth peak, lead times per friction model and the reactive baseline."""
    vehicle = PRESETS[vehicle_name]
    result = simulate(fishhook(amplitude=amplitude, speed=speed), vehicle)
    peak = float(np.max(np.abs(result.truth["ltr"])))
    cells = []
    for friction in FRICTION:
        run = run_core(result, vehicle, prediction_config=PredictionConfig(friction=friction))
        leads = lead_times(run, LIMIT)
        if math.isfinite(leads["t_limit"]):
            cells.append(f"{friction}: caution {leads['caution']:.2f} s, critical "
                         f"{leads['critical']:.2f} s")
        else:
            cells.append(f"{friction}: max level {run['level'].max()} (no 0.9 crossing: "
                         f"{'FALSE' if run['level'].max() else 'no'} warning)")
    t_base = first_time(run["t"], reactive(run) & (run["t"] <= leads["t_limit"]))
    base = leads["t_limit"] - t_base
    print(f"  {vehicle_name} {math.degrees(amplitude):5.1f} deg {speed * 3.6:.0f} km/h: "
          f"truth peak |LTR| {peak:.2f}, reaches 0.9 at {leads['t_limit']:.2f} s | "
          + " | ".join(cells) + f" | reactive {base:.2f} s")


def sweep() -> None:
    """Lead times over fishhook amplitudes from the smallest that lifts a wheel upward."""
    speed = 65.0 / 3.6
    for name in PRESETS:
        try:
            smallest = smallest_lift_amplitude(PRESETS[name], speed)
        except ValueError as exc:
            print(f"  {name}: {exc}; sweep of non-lifting amplitudes instead")
            for deg in (10.0, 14.0, 18.0, 25.0, 35.0):
                lead_row(name, math.radians(deg), speed)
            continue
        print(f"  {name}: smallest lifting amplitude {math.degrees(smallest):.2f} deg")
        for factor in (0.8, 0.9, 1.0, 1.1, 1.25, 1.5):
            lead_row(name, smallest * factor, speed)


def rmse() -> None:
    """RMSE of the 1 s-ahead predicted LTR against the plant's LTR 1 s later."""
    for name, vehicle in PRESETS.items():
        for scenario in ("lane_change_80", "lane_change_120", "fishhook"):
            result = simulate(scenario, vehicle)
            cells = []
            for steering in ("hold", "extrapolate"):
                for friction in FRICTION:
                    cfg = PredictionConfig(steering=steering, friction=friction)
                    run = run_core(result, vehicle, prediction_config=cfg)
                    cells.append(f"{steering}/{friction} {ahead_rmse(run, result):.3f}")
            run = run_core(result, vehicle)
            now = np.sqrt(np.nanmean((run["ltr"] - run["truth_ltr"]) ** 2))
            persistence = ahead_rmse(dict(run, ltr_ahead=run["ltr"]), result)
            print(f"  {name} {scenario}: 1 s-ahead RMSE " + ", ".join(cells)
                  + f"; persistence (current estimate as the 1 s-ahead value) "
                  f"{persistence:.3f}; current-LTR RMSE {now:.3f}")


def ahead_rmse(run: dict[str, np.ndarray], result) -> float:
    """RMSE of ``ltr_ahead`` against the truth LTR ``AHEAD`` s later (up to the run's end)."""
    t = run["t"]
    later = t + AHEAD
    ok = np.isfinite(run["ltr_ahead"]) & (later <= result.truth["t"][-1])
    truth = np.interp(later[ok], result.truth["t"], result.truth["ltr"])
    return float(np.sqrt(np.mean((run["ltr_ahead"][ok] - truth) ** 2)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--soak-minutes", type=float, default=30.0)
    args = parser.parse_args(argv)
    print("== cost")
    timing()
    print("== 1 s-ahead prediction quality")
    rmse()
    print("== fishhook lead times before the plant's |LTR| reaches 0.9")
    sweep()
    print(f"== false warnings on {args.soak_minutes:.0f} min of random normal driving")
    soak(args.soak_minutes)
    return 0


if __name__ == "__main__":
    sys.exit(main())
