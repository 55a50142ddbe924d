"""Estimator accuracy against the alternatives on the truth plant, and per-step cost.

Prints, per preset and scenario (mean over seeds), the filter's roll and side-slip RMSE and the
roll RMSE of kinematic roll, calibrated kinematic roll (offset from the first standstill or the
filter's bias state), quasi-static roll and the open-loop model, with the ratio of the filter
to the best alternative; then the median and p99 cost of one filter step (predict + update) and
of one full pipeline step (filter + horizon prediction + warning logic) with load learning off
and on, interleaved in one run.

``--family`` prints the mismatch family instead (:mod:`roll_predictor.plant.mismatch`: filter
configured with the preset, plant off-nominal, cab-mounted IMU, low-speed turns): per case the
roll RMSE of the filter, of the correctly configured filter and of the calibrated kinematic
estimate, the ratios the acceptance asks for, the active share of the moving time and the
largest step of the published roll.

    .venv/bin/python benchmarks/bench_estimator.py [--seeds 3] [--learning on|off]
    .venv/bin/python benchmarks/bench_estimator.py --costs-only
    .venv/bin/python benchmarks/bench_estimator.py --family [--groups parameter,cab,low_speed]
    .venv/bin/python benchmarks/bench_estimator.py --family recording [--seeds 3]
    .venv/bin/python benchmarks/bench_estimator.py --family recording --plant commonroad

``--family recording`` runs the replica of a tractor's first recording
(:mod:`roll_predictor.plant.replica`: terrain, hand-wheel lash, CAN delays, cab, tilted IMU,
tight turns), configured with ``config/class8_tractor.yaml`` (typical values) and learning as
that file and ``--learning`` say: per seed the gravity-referenced roll RMSE (against the INS),
the body roll and bank RMSE, the calibrated kinematic estimate, the mean gravity-referenced
error, the active share and the final h_s; then the same with the delays, the pitch
compensation, the priors of an unlevel start and the cab in the roll model changed, one at a
time (what each costs, and how much a cab's roll gradient may be off). ``--plant commonroad``
drives the replica's turns with the CommonRoad medium truck instead, configured with
``config/commonroad_medium_truck.yaml`` over the tractor file (its sensors and cab, the IMU
height of its cab).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from roll_predictor.estimation.estimator import RollEstimator
from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import events, feed
from roll_predictor.params import configs_from_parameters, flat_parameters_from_yaml
from roll_predictor.pipeline import RollPipeline
from roll_predictor.plant import simulate
from roll_predictor.plant.accuracy import (
    ALTERNATIVES,
    case_accuracy,
    recording_accuracy,
    roll_accuracy,
)
from roll_predictor.plant.commonroad import CommonRoadConfig
from roll_predictor.plant.kinds import PLANT_NAMES
from roll_predictor.plant.mismatch import family
from roll_predictor.plant.replica import COMMONROAD_CAB, COMMONROAD_DT, simulate_recording

SCENARIOS = ("lane_change_80", "lane_change_120", "steady_turn", "ramp_steer", "fishhook",
             "normal_driving", "straight", "banked_straight")


def accuracy_table(seeds: int, **configs) -> None:
    """Print the accuracy table (RMSE in degrees, mean over ``seeds``).

    ``configs`` go to :func:`run_core`, as in :func:`family_table`.
    """
    head = (f"{'preset':15s} {'scenario':16s} {'roll':>6s} {'beta':>6s} "
            + " ".join(f"{n:>12s}" for n in ALTERNATIVES) + f" {'filter/best':>11s}")
    print(head)
    for name, vehicle in PRESETS.items():
        for scenario in SCENARIOS:
            rows = [roll_accuracy(simulate(scenario, vehicle, seed=s), vehicle, **configs)
                    for s in range(seeds)]
            mean = {k: statistics.fmean(r[k] for r in rows) for k in rows[0]}
            alts = " ".join(f"{mean[n]:12.3f}" for n in ALTERNATIVES)
            print(f"{name:15s} {scenario:16s} {mean['filter_roll']:6.3f} "
                  f"{mean['filter_beta']:6.3f} {alts} "
                  f"{mean['filter_roll'] / mean['best_alternative']:11.2f}", flush=True)


def family_table(seeds: int, groups: tuple[str, ...], label: str = "", **configs) -> None:
    """Print the mismatch family (RMSE in degrees, mean over ``seeds``).

    ``configs`` go to :func:`run_core` (e.g. ``load_estimation_config``); ``label`` heads the
    table. Columns: the filter against the roll of the IMU's body (frame plus cab), against
    the frame alone, the correctly configured filter, the calibrated kinematic estimate,
    filter / correct, filter / calibrated kinematic, active share of the moving time, largest
    step of the published roll [deg].
    """
    print(f"\nmismatch family{': ' + label if label else ''}; seeds 0..{seeds - 1}; RMSE from "
          "30 s on (parameter and cab cases on normal driving), whole run (low speed)")
    print(f"{'preset':15s} {'case':30s} {'filter':>6s} {'frame':>6s} {'correct':>7s} "
          f"{'cal.kin':>7s} {'/corr':>6s} {'/kin':>6s} {'active':>6s} {'step':>5s}")
    for name, vehicle in PRESETS.items():
        for case in family(vehicle, groups):
            rows = [case_accuracy(case, vehicle, seed=s, **configs) for s in range(seeds)]
            m = {k: statistics.fmean(r[k] for r in rows) for k in rows[0]}
            print(f"{name:15s} {case.name:30s} {m['filter']:6.3f} {m['filter_frame']:6.3f} "
                  f"{m['correct']:7.3f} {m['calibrated_kinematic']:7.3f} "
                  f"{m['filter'] / m['correct']:6.2f} "
                  f"{m['filter'] / m['calibrated_kinematic']:6.2f} {m['active_moving']:6.3f} "
                  f"{max(r['max_step'] for r in rows):5.2f}", flush=True)


#: The user's configuration of the replica's truck (typical values, not fitted).
RECORDING_CONFIG = Path(__file__).resolve().parents[1] / "config" / "class8_tractor.yaml"
#: The CommonRoad truck's configuration (its equivalent linear parameters), loaded over it.
COMMONROAD_CONFIG = RECORDING_CONFIG.with_name("commonroad_medium_truck.yaml")
#: What the recording table switches off, one at a time: (label, parameter overrides).
RECORDING_VARIANTS: tuple[tuple[str, dict], ...] = (
    ("as configured", {}),
    ("no input delays", {"steering.delay": 0.0, "speed.delay": 0.0}),
    ("no pitch compensation", {"imu.pitch_compensation": False}),
    ("default priors (level start)", {"filter.initial_bank_std": [0.002, 0.0005],
                                      "filter.initial_bias_std": [0.5, 0.01, 0.01]}),
    ("no cab in the roll model", {"imu.cab_roll_gradient": 0.0}),
    ("cab 0.5 deg/(m/s^2)", {"imu.cab_roll_gradient": 0.0087}),
    ("cab 1.5 deg/(m/s^2)", {"imu.cab_roll_gradient": 0.026}),
)


def recording_table(seeds: int, learning: str, variants: int, plant: str = "ours") -> None:
    """Print the recording replica's figures per seed (RMSE in degrees) on ``plant``."""
    files, settings = [RECORDING_CONFIG], CommonRoadConfig(dt=COMMONROAD_DT)
    if plant == "commonroad":
        files.append(COMMONROAD_CONFIG)
    flat = flat_parameters_from_yaml(files)
    flat["load_estimation.enabled"] = learning == "on"
    if plant == "commonroad":
        flat["imu.lever_arm"] = COMMONROAD_CAB.imu_height_above_roll_axis
    print(f"\nrecording replica on the {plant} plant, {' + '.join(f.name for f in files)}, "
          f"learning {learning}; RMSE over the whole run (moving, active) from a cold start")
    print(f"{'variant':30s} {'seed':>4s} {'gravity':>7s} {'body':>6s} {'bank':>6s} "
          f"{'cal.kin':>7s} {'/kin':>5s} {'mean':>6s} {'active':>6s} {'h_s':>5s}")
    results = [simulate_recording(seed, **({"plant": settings} if plant == "commonroad" else {}))
               for seed in range(seeds)]
    for label, overrides in RECORDING_VARIANTS[:variants]:
        configs = configs_from_parameters(flat | overrides)
        rows = []
        for seed, result in enumerate(results):
            r = recording_accuracy(result, configs)
            rows.append(r)
            print(f"{label:30s} {seed:4d} {r['gravity']:7.3f} {r['body']:6.3f} {r['bank']:6.3f} "
                  f"{r['calibrated_kinematic']:7.3f} "
                  f"{r['gravity'] / r['calibrated_kinematic']:5.2f} {r['mean_gravity']:6.2f} "
                  f"{r['active_moving']:6.3f} {r['roll_moment_arm']:5.2f}", flush=True)
        mean = {k: statistics.fmean(r[k] for r in rows) for k in rows[0]}
        print(f"{label:30s} {'mean':>4s} {mean['gravity']:7.3f} {mean['body']:6.3f} "
              f"{mean['bank']:6.3f} {mean['calibrated_kinematic']:7.3f} "
              f"{max(r['gravity'] / r['calibrated_kinematic'] for r in rows):5.2f} "
              f"(worst seed)", flush=True)


def _quantiles(samples: list[float]) -> str:
    us = np.array(samples) * 1e6
    return f"median {np.median(us):6.1f} us, p99 {np.percentile(us, 99):6.1f} us"


def step_costs() -> None:
    """Print the per-step cost of the filter alone and of the whole pipeline."""
    vehicle = PRESETS["paper_loaded"]
    result = simulate("normal_driving", vehicle, seed=0)
    imu = result.imu
    est = RollEstimator(vehicle)
    speed = float(np.median(result.speed_sensor["speed"]))
    filter_costs = []
    for i in range(1, len(imu["t"])):
        z = {"yaw_rate": float(imu["gyro_z"][i]), "roll_rate": float(imu["gyro_x"][i]),
             "lateral_accel": float(imu["acc_y"][i])}
        start = time.perf_counter()
        est.predict(0.01, speed, 0.01)
        est.update(z)
        filter_costs.append(time.perf_counter() - start)
    print(f"filter step (predict + update): {_quantiles(filter_costs)}")
    pipelines = {learning: RollPipeline(vehicle, load_estimation=LoadEstimationConfig(
        enabled=learning == "on")) for learning in ("off", "on")}
    pipe_costs: dict[str, list[float]] = {learning: [] for learning in pipelines}
    for t, name, value in events(result):  # interleaved: both see the same machine load
        for learning, pipeline in pipelines.items():
            start = time.perf_counter()
            feed(pipeline, t, name, value)
            if name == "imu":
                pipe_costs[learning].append(time.perf_counter() - start)
    for learning, costs in pipe_costs.items():
        print(f"pipeline IMU step (filter + 3 s prediction + warning), learning {learning}: "
              f"{_quantiles(costs)}")
    ratio = statistics.median(pipe_costs["on"]) / statistics.median(pipe_costs["off"])
    print(f"pipeline step median, learning on / off: {ratio:.2f}")


def main() -> None:
    """Run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--family", nargs="?", const="mismatch",
                        choices=("mismatch", "recording"),
                        help="print a family instead of the standard table: the mismatch "
                             "family (default) or the recording replica")
    parser.add_argument("--variants", type=int, default=len(RECORDING_VARIANTS),
                        help="recording family: how many of its variants to run (1: as "
                             "configured only)")
    parser.add_argument("--plant", choices=PLANT_NAMES, default="ours",
                        help="recording family: the truth plant driving the replica's turns")
    parser.add_argument("--groups", default="parameter,cab,low_speed",
                        help="family groups (comma-separated: parameter, cab, low_speed)")
    parser.add_argument("--learning", choices=("on", "off"), default="on",
                        help="load_estimation.enabled (default on, the shipped default)")
    parser.add_argument("--costs-only", action="store_true",
                        help="print only the per-step costs")
    args = parser.parse_args()
    if args.costs_only:
        step_costs()
        return
    configs = {"load_estimation_config": LoadEstimationConfig(enabled=args.learning == "on")}
    if args.family == "recording":
        recording_table(args.seeds, args.learning, args.variants, args.plant)
        return
    if args.family:
        family_table(args.seeds, tuple(args.groups.split(",")), f"learning {args.learning}",
                     **configs)
        return
    accuracy_table(args.seeds, **configs)
    step_costs()


if __name__ == "__main__":
    main()
