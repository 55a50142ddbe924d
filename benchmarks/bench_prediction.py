"""Benchmark of the rollover prediction and warnings on the truth plant (prints figures).

    PYTHONPATH=. python benchmarks/bench_prediction.py [--soak-minutes 30]
    PYTHONPATH=. python benchmarks/bench_prediction.py --oracle [--family nominal|mismatch|all]
    PYTHONPATH=. python benchmarks/bench_prediction.py --attribution | --critical-runs
    PYTHONPATH=. python benchmarks/bench_prediction.py --leads-only [--warm-up 30] [--no-learning]
    PYTHONPATH=. python benchmarks/bench_prediction.py --soak-only PRESET [--soak-minutes 30]
    PYTHONPATH=. python benchmarks/bench_prediction.py --faithful [--fork-period 0.02]
    PYTHONPATH=. python benchmarks/bench_prediction.py --sweeps [NAME,...] [--plant both]
    PYTHONPATH=. python benchmarks/bench_prediction.py --counter-steer START END

``--plant ours|commonroad|both`` (``--oracle``, ``--leads-only``, ``--faithful``, ``--sweeps``):
the project's plant with the presets, or the CommonRoad medium truck
(:mod:`roll_predictor.plant.commonroad`) configured with its linear equivalent.
``--sweeps``: the severity sweeps of :mod:`roll_predictor.plant.sweeps` (each straddling
|LTR| 0.9 where the plant can): per run the lead rule of each warning level
(:mod:`roll_predictor.sweep_evaluation`) and the held-steer figures, per sweep their summary
and the monotonicity of the first warnings.

Figures: median cost of one horizon prediction with covariance; false warnings per hour on
randomised normal driving (both presets); warning lead times over a sweep of fishhook
amplitudes (loaded and unloaded, with and without the friction cap) against a reactive
baseline (warn when the current estimated |LTR| >= 0.9); RMSE of the 1 s-ahead predicted LTR
against the plant's realised LTR.

``--oracle``: the held-steer oracle (:mod:`roll_predictor.plant.oracle`). Every
``--fork-period`` seconds of the steering part of each run the truth plant is forked with the
steering held; its time to |LTR| >= ``prediction.ltr_limit`` is compared with the shipped
prediction at the same instant: TTR error (predicted - oracle) where both cross within the
horizon, false / missed criticals (only one of them crosses within ``warning.critical_time``),
the same for ``caution_time``, and the shipped level 2 against the oracle. One row per run and
one per family: ``nominal`` (plant = configuration) and the mismatch family (configuration
nominal, the plant's friction, cornering stiffness, load degression, roll moment arm, roll
stiffness or tyre relaxation length changed), both presets.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from multiprocessing import Pool

import numpy as np

from roll_predictor.estimation.estimator import EstimatorConfig
from roll_predictor.inputs import InputConfig
from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.offline import AHEAD, collect, events, feed, first_time, lead_times, run_core
from roll_predictor.pipeline import RollPipeline
from roll_predictor.plant import (
    PlantConfig,
    fishhook,
    random_normal_driving,
    simulate,
    smallest_lift_amplitude,
)
from roll_predictor.plant.kinds import PLANT_NAMES, default_config, plant_vehicles
from roll_predictor.plant.oracle import (
    HeldSteerOracle,
    compare,
    first_within,
    fork_window,
    summary,
)
from roll_predictor.plant.scenarios import KMH, double_lane_change, get_scenario, quasi_steady_turn
from roll_predictor.plant.sweep_evaluation import leads_of, sweep_monotonicity
from roll_predictor.plant.sweeps import SWEEP_NAMES, SweepRun
from roll_predictor.plant.sweeps import sweep as severity_sweep
from roll_predictor.plant.warm_up import with_warm_up
from roll_predictor.prediction.anchor import HorizonAnchor
from roll_predictor.prediction.horizon import PredictionConfig, Predictor
from roll_predictor.prediction.warning import CRITICAL, WarningConfig, runs

LIMIT = 0.9
FRICTION = ("brush", "anchored")
#: The loaded fishhook sweep: amplitudes as multiples of the smallest that lifts a wheel.
LIFT_FACTORS = (0.8, 0.9, 1.0, 1.1, 1.25, 1.5)


def trucks(plants: tuple[str, ...]) -> list[tuple[str, str]]:
    """``(plant, truck)`` pairs: the presets on the project's plant, the CommonRoad truck."""
    return [(plant, name) for plant in plants for name in plant_vehicles(plant)]


def truck(plant: str, name: str):
    """Return the configured vehicle (= the plant's, nominal) and the plant configuration."""
    return plant_vehicles(plant)[name], default_config(plant)


def plants_of(choice: str) -> tuple[str, ...]:
    """``--plant``: one plant or ``both``."""
    return PLANT_NAMES if choice == "both" else (choice,)


def timing(repeats: int = 5000) -> None:
    """Median and 99th percentile of one prediction (warm cache) and one cache miss.

    Per friction model, interleaved in one run (the ratio is the figure that survives a loaded
    machine); the 'anchored' prediction learns its axles from the state (as the pipeline's
    anchor does once per horizon).
    """
    predictors = {friction: Predictor(PRESETS["paper_loaded"], PredictionConfig(friction=friction))
                  for friction in FRICTION}
    x, p = np.array([0.01, 0.1, 0.02, 0.03]), np.diag([1e-4, 1e-4, 1e-3, 1e-4])
    costs: dict[str, list[float]] = {friction: [] for friction in FRICTION}
    for predictor in predictors.values():
        predictor.predict(x, p, 22.2, 0.05)
    for _ in range(repeats):
        for friction, predictor in predictors.items():
            t0 = time.perf_counter()
            predictor.predict(x, p, 22.2, 0.05, 0.01)
            costs[friction].append(time.perf_counter() - t0)
    medians = {}
    for friction, predictor in predictors.items():
        miss = []
        for speed in np.arange(10.0, 30.0, 2.0):
            t0 = time.perf_counter()
            predictor.horizon_model(speed)
            miss.append(time.perf_counter() - t0)
        costs_us = 1e6 * np.array(costs[friction])
        medians[friction] = float(np.median(costs_us))
        print(f"{friction}: one prediction ({predictor.config.n_steps} steps, covariance): "
              f"median {medians[friction]:.1f} us, p99 {np.percentile(costs_us, 99):.1f} us; "
              f"new speed bin: median {1e3 * np.median(miss):.2f} ms")
    print(f"anchored / brush: {medians['anchored'] / medians['brush']:.2f}")


def reactive(run: dict[str, np.ndarray]) -> np.ndarray:
    """Reactive baseline: warning whenever the current estimated |LTR| >= the limit."""
    return np.nan_to_num(np.abs(run["ltr"])) >= LIMIT


def soak(minutes: float, seed: int = 7, frictions: tuple[str, ...] = FRICTION,
         presets: tuple[str, ...] = tuple(PRESETS)) -> None:
    """Print the false warnings per hour on randomised normal driving."""
    scenario = random_normal_driving(60.0 * minutes, seed=seed)
    for name in presets:
        vehicle = PRESETS[name]
        t0 = time.perf_counter()
        print(f"  soak {name}: simulating {minutes:.0f} min ...", flush=True)
        result = simulate(scenario, vehicle, seed=seed)
        print(f"  soak {name}: running the core ({time.perf_counter() - t0:.0f} s so far) ...",
              flush=True)
        for friction in frictions:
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


def lead_row(plant: str, vehicle_name: str, amplitude: float, speed: float,
             seen: "Seen | None" = None) -> None:
    """One fishhook: truth peak, lead times per friction model and the reactive baseline.

    ``seen``: what the pipeline saw before (``--warm-up``, ``--[no-]learning``; None: cold start,
    both friction models); leads and peak over the manoeuvre only.
    """
    vehicle, config = truck(plant, vehicle_name)
    seen = seen or Seen()
    frictions = FRICTION if seen == Seen() else (PredictionConfig().friction,)
    result = simulate(seen.scenario(fishhook(amplitude=amplitude, speed=speed)), vehicle,
                      config=config)
    peak = float(np.max(np.abs(result.truth["ltr"][result.truth["t"] >= seen.warm_up])))
    cells = []
    for friction in frictions:
        run = run_core(result, vehicle, prediction_config=PredictionConfig(friction=friction),
                       load_estimation_config=seen.load_estimation())
        after = run["t"] >= seen.warm_up
        run = {k: v[after] if isinstance(v, np.ndarray) and v.shape == after.shape else v
               for k, v in run.items()}
        leads = lead_times(run, LIMIT)
        if math.isfinite(leads["t_limit"]):
            cells.append(f"{friction}: caution {leads['caution']:.2f} s, critical "
                         f"{leads['critical']:.2f} s")
        else:
            cells.append(f"{friction}: max level {run['level'].max()} (no 0.9 crossing: "
                         f"{'FALSE' if run['level'].max() else 'no'} warning)")
    t_base = first_time(run["t"], reactive(run) & (run["t"] <= leads["t_limit"]))
    base = leads["t_limit"] - t_base
    print(f"  {plant} {vehicle_name} {math.degrees(amplitude):5.1f} deg {speed * 3.6:.0f} km/h: "
          f"truth peak |LTR| {peak:.2f}, reaches 0.9 at {leads['t_limit'] - seen.warm_up:.2f} s "
          f"| " + " | ".join(cells) + f" | reactive {base:.2f} s", flush=True)


def sweep(seen: "Seen | None" = None, plants: tuple[str, ...] = ("ours",)) -> None:
    """Lead times over fishhook amplitudes from the smallest that lifts a wheel upward."""
    speed = 65.0 / 3.6
    for plant, name in trucks(plants):
        vehicle, config = truck(plant, name)
        try:
            smallest = smallest_lift_amplitude(vehicle, speed, config)
        except ValueError as exc:
            print(f"  {plant} {name}: {exc}; sweep of non-lifting amplitudes instead")
            for deg in (10.0, 14.0, 18.0, 25.0, 35.0):
                lead_row(plant, name, math.radians(deg), speed, seen)
            continue
        print(f"  {plant} {name}: smallest lifting amplitude {math.degrees(smallest):.2f} deg")
        for factor in LIFT_FACTORS:
            lead_row(plant, name, smallest * factor, speed, seen)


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


#: Most forks per run (a quasi-steady turn's window is long).
MAX_FORKS = 50
#: Mismatched plants: (name, plant vehicle changes (factor per field), plant config changes).
MISMATCH: tuple[tuple[str, dict[str, float], dict[str, float]], ...] = (
    ("mu 0.6", {}, {"mu": 0.6}), ("mu 1.0", {}, {"mu": 1.0}),
    ("K -20%", {"front_cornering_stiffness": 0.8, "rear_cornering_stiffness": 0.8}, {}),
    ("K +20%", {"front_cornering_stiffness": 1.2, "rear_cornering_stiffness": 1.2}, {}),
    ("degression 0", {}, {"load_degression": 0.0}),
    ("degression 0.4", {}, {"load_degression": 0.4}),
    ("h_s -10%", {"roll_moment_arm": 0.9}, {}), ("h_s +10%", {"roll_moment_arm": 1.1}, {}),
    ("K_phi -15%", {"roll_stiffness": 0.85}, {}), ("K_phi +15%", {"roll_stiffness": 1.15}, {}),
    ("relaxation 0.3 m", {}, {"relaxation_length": 0.3}),
    ("relaxation 1.2 m", {}, {"relaxation_length": 1.2}),
)


def mismatched(vehicle, factors: dict[str, float]):
    """``vehicle`` with the named fields scaled by their factors."""
    return dataclasses.replace(vehicle, **{k: getattr(vehicle, k) * f for k, f in factors.items()})


def oracle_scenarios(plant: str, preset: str, family: str) -> list:
    """Return the sweep of one truck.

    Lane changes, a double lane change, quasi-steady turns, a ramp steer and fishhooks around
    the nominal truck's smallest lifting amplitude (the mismatch family runs a subset).
    """
    vehicle, config = truck(plant, preset)
    try:
        lift = smallest_lift_amplitude(vehicle, 65.0 * KMH, config)
        hooks = (0.8, 1.0, 1.25) if family == "nominal" else (1.1,)
        amplitudes = [lift * f for f in hooks]
    except ValueError:
        amplitudes = [math.radians(d) for d in ((14.0, 25.0, 35.0) if family == "nominal"
                                                else (30.0,))]
    turn = ((70.8, 40.0 * KMH, 75.0 * KMH) if preset == "paper_unloaded"
            else (70.8, 30.0 * KMH, 55.0 * KMH))
    base = [("lane_change_80", ())]
    base += [("fishhook", (a, 65.0 * KMH, f"fishhook_{math.degrees(a):.1f}deg"))
             for a in amplitudes]
    if family == "nominal":
        base += [("double_lane_change", (80.0 * KMH,)), ("quasi_steady_turn", turn),
                 ("lane_change_120", ()), ("ramp_steer", ()),
                 ("quasi_steady_turn", (40.0, 30.0 * KMH, 45.0 * KMH, 30.0))]
    return base


#: Scenario constructors of the sweep (a job carries the name and arguments: picklable).
_MAKERS = {"double_lane_change": double_lane_change, "quasi_steady_turn": quasi_steady_turn,
           "fishhook": lambda a, v, name: fishhook(amplitude=a, speed=v, name=name)}


def make_scenario(kind: str, args: tuple):
    """Return the scenario of a sweep entry."""
    return _MAKERS[kind](*args) if kind in _MAKERS else get_scenario(kind)


@dataclasses.dataclass(frozen=True)
class Seen:
    """What the pipeline has seen of the truck before a run (``--warm-up``, ``--[no-]learning``).

    ``warm_up`` [s]: normal driving in front of each manoeuvre (0: none, the filter starts
    with the manoeuvre; :mod:`roll_predictor.plant.warm_up`), forks only after it;
    ``learning``: ``load_estimation.enabled`` (None: its default).
    """

    warm_up: float = 0.0
    learning: bool | None = None

    def scenario(self, scenario):
        """Return the run's scenario (the warm-up in front when there is one)."""
        return with_warm_up(scenario, self.warm_up) if self.warm_up > 0.0 else scenario

    def forks(self, result, period: float) -> np.ndarray:
        """Fork instants over the steering part of the manoeuvre (after the warm-up)."""
        return fork_window(result, period, start=self.warm_up)

    def label(self) -> str:
        """How the runs were started, for the printed header."""
        start = f"after {self.warm_up:.0f} s of normal driving" if self.warm_up else "cold"
        return f"{start}, load_estimation.enabled {str(self.load_estimation().enabled).lower()}"

    def load_estimation(self) -> LoadEstimationConfig:
        """Return the runs' load estimation configuration."""
        if self.learning is None:
            return LoadEstimationConfig()
        return LoadEstimationConfig(enabled=self.learning)


def oracle_job(job: tuple) -> tuple[str, str, str, dict]:
    """Simulate one run, run the shipped core and fork the plant (one worker's task)."""
    plant, preset, family, spec, factors, plant_changes, period, seen = job
    scenario = seen.scenario(make_scenario(*spec))
    configured, config = truck(plant, preset)
    plant_vehicle = mismatched(configured, factors)
    if plant == "ours":
        config = PlantConfig(**plant_changes)
    pcfg, wcfg = PredictionConfig(), WarningConfig()
    result = simulate(scenario, plant_vehicle, config=config)
    run = run_core(result, configured, prediction_config=pcfg, warning_config=wcfg,
                   load_estimation_config=seen.load_estimation())
    oracle = HeldSteerOracle(scenario, plant_vehicle, config, horizon=pcfg.horizon,
                             limit=pcfg.ltr_limit)
    times = seen.forks(result, period)
    if len(times) > MAX_FORKS:  # long quasi-steady runs: evenly spread over the window
        times = times[np.linspace(0, len(times) - 1, MAX_FORKS).round().astype(int)]
    forks = oracle.forks(result, times)
    row = compare(forks, run, wcfg.critical_time, wcfg.caution_time)
    after = result.truth["t"] >= seen.warm_up
    row["peak"] = np.array([float(np.max(np.abs(result.truth["ltr"][after])))])
    return preset, family, scenario.name, row


def oracle_table(family: str, period: float, workers: int, seen: Seen = Seen(),
                 plants: tuple[str, ...] = ("ours",)) -> None:
    """Print the oracle comparison per run and per family.

    The mismatch family changes the project's plant (its vehicle fields and friction, tyres);
    the CommonRoad truck is a mismatch of its own and runs the nominal family only.
    """
    jobs = []
    for plant, preset in trucks(plants):
        if family in ("nominal", "all"):
            jobs += [(plant, preset, "nominal", sc, {}, {}, period, seen)
                     for sc in oracle_scenarios(plant, preset, "nominal")]
        if family in ("mismatch", "all") and plant == "ours":
            for name, factors, changes in MISMATCH:
                jobs += [(plant, preset, name, sc, factors, changes, period, seen)
                         for sc in oracle_scenarios(plant, preset, "mismatch")]
    t0 = time.perf_counter()
    with Pool(workers) as pool:
        done = pool.map(oracle_job, jobs, chunksize=1)
    print(f"  {len(jobs)} runs in {time.perf_counter() - t0:.0f} s ({workers} workers)")
    head = (f"  {'preset':13s} {'family':16s} {'run':28s} {'peak':>5s} {'forks':>5s} "
            f"{'both':>4s} {'err med':>7s} {'p90|e|':>6s} {'fCrit':>6s} {'mCrit':>6s} "
            f"{'fCaut':>6s} {'mCaut':>6s} {'fL2':>6s} {'mL2':>6s}")
    print(head)
    for preset, fam, name, row in done:
        peak = row.pop("peak")[0]
        print(_oracle_line(preset, fam, name, summary([row]), f"{peak:5.2f}"))
    print("  -- per family")
    groups: dict[tuple[str, str], list] = {}
    for preset, fam, name, row in done:
        groups.setdefault(("both", fam), []).append(row)
        groups.setdefault((preset, "all"), []).append(row)
    groups[("both", "all")] = [row for _, _, _, row in done]
    for (preset, fam), rows in groups.items():
        print(_oracle_line(preset, fam, "", summary(rows), "     "))


def _oracle_line(preset: str, family: str, name: str, s: dict, peak: str) -> str:
    if not s["forks"]:
        return f"  {preset:13s} {family:16s} {name:28s} {peak} no forks"
    pct = [100.0 * s[k] for k in ("false_critical", "missed_critical", "false_caution",
                                  "missed_caution", "level_false_critical",
                                  "level_missed_critical")]
    return (f"  {preset:13s} {family:16s} {name:28s} {peak} {s['forks']:5d} {s['both']:4d} "
            f"{s['error_median']:7.2f} {s['error_p90']:6.2f} "
            + " ".join(f"{p:5.1f}%" for p in pct))


NO_RESIDUAL = "no held model residual"
LOAD_ESTIMATION = "load_estimation.enabled (filter too)"
#: Attribution of the false criticals on mismatched plants: (plant, variant, plant vehicle
#: factors, plant config changes, predictor vehicle factors, prediction config changes).
#: The variants give the *horizon* (not the filter) what the plant is, one cause at a time.
ATTRIBUTION: tuple[tuple[str, str, dict, dict, dict, dict], ...] = (
    ("nominal", "shipped", {}, {}, {}, {}),
    ("h_s -10%", "shipped", {"roll_moment_arm": 0.9}, {}, {}, {}),
    ("h_s -10%", "horizon with the plant's h_s", {"roll_moment_arm": 0.9}, {},
     {"roll_moment_arm": 0.9}, {}),
    ("h_s -10%", NO_RESIDUAL, {"roll_moment_arm": 0.9}, {}, {}, {}),
    ("h_s -10%", LOAD_ESTIMATION, {"roll_moment_arm": 0.9}, {}, {}, {}),
    ("mu 0.6", "shipped", {}, {"mu": 0.6}, {}, {}),
    ("mu 0.6", "prediction.mu 0.6", {}, {"mu": 0.6}, {}, {"mu": 0.6}),
    ("degression 0.4", "shipped", {}, {"load_degression": 0.4}, {}, {}),
    ("degression 0.4", "prediction.load_degression 0.4", {}, {"load_degression": 0.4}, {},
     {"load_degression": 0.4}),
)


class _NoResidual(HorizonAnchor):
    """Anchor whose model residual stays zero (the attribution's 'no held model residual')."""

    def update(self, *args, **kwargs) -> None:
        """Learn the axles as usual, then drop the residual."""
        super().update(*args, **kwargs)
        self.residual = np.zeros_like(self.residual)


def attribution_job(job: tuple) -> tuple[str, str, dict]:
    """Run the loaded 1.1 x smallest-lift fishhook on one plant with one horizon variant."""
    (plant_name, variant, plant_factors, plant_changes, horizon_factors, pcfg_changes), seen = job
    configured = PRESETS["paper_loaded"]
    amplitude = 1.1 * smallest_lift_amplitude(configured, 65.0 * KMH)
    scenario = seen.scenario(fishhook(amplitude=amplitude, speed=65.0 * KMH))
    plant_vehicle = mismatched(configured, plant_factors)
    config = PlantConfig(**plant_changes)
    pcfg, wcfg = PredictionConfig(**pcfg_changes), WarningConfig()
    result = simulate(scenario, plant_vehicle, config=config)
    pipeline = RollPipeline(configured, EstimatorConfig(), pcfg, wcfg, InputConfig(),
                            LoadEstimationConfig(enabled=True) if variant == LOAD_ESTIMATION
                            else seen.load_estimation())
    pipeline.predictor = Predictor(mismatched(configured, horizon_factors), pcfg,
                                   noise=pipeline.estimator.config.noise)
    anchor = _NoResidual if variant == NO_RESIDUAL else HorizonAnchor
    pipeline.anchor = anchor(pipeline.predictor.axles, pcfg.residual_time_constant)
    run = collect([step for t, name, value in events(result)
                   if (step := feed(pipeline, t, name, value)) is not None])
    oracle = HeldSteerOracle(scenario, plant_vehicle, config, horizon=pcfg.horizon,
                             limit=pcfg.ltr_limit)
    forks = oracle.forks(result, seen.forks(result, 0.1))
    row = compare(forks, run, wcfg.critical_time, wcfg.caution_time)
    # forks whose prediction is a crossing *now*: the filter's current |LTR| >= the limit
    row["now"] = np.nan_to_num(row["predicted"], nan=1.0) == 0.0
    row["peak"] = float(np.max(np.abs(result.truth["ltr"][result.truth["t"] >= seen.warm_up])))
    return plant_name, variant, row


def attribution(workers: int, seen: Seen = Seen()) -> None:
    """Print the false criticals of the attribution variants (forks every 0.1 s)."""
    with Pool(workers) as pool:
        done = pool.map(attribution_job, [(a, seen) for a in ATTRIBUTION], chunksize=1)
    for plant_name, variant, row in done:
        peak, now = row.pop("peak"), row.pop("now")
        s = summary([row])
        false_now = np.mean(now & ~row["oracle_critical"])
        print(f"  {plant_name:15s} {variant:32s} peak {peak:.2f} forks {s['forks']:3d} false "
              f"crit {100 * s['false_critical']:5.1f}% (of which current |LTR| >= limit "
              f"{100 * false_now:4.1f}%), missed {100 * s['missed_critical']:4.1f}%")


def critical_runs_job(job: tuple) -> str:
    """One run's uninterrupted spells of the critical raise condition and its critical lead."""
    label, spec, factors, changes = job
    configured = PRESETS["paper_loaded"]
    scenario = make_scenario(*spec)
    result = simulate(scenario, mismatched(configured, factors), config=PlantConfig(**changes))
    pipeline = RollPipeline(configured, EstimatorConfig(), PredictionConfig(), WarningConfig(),
                            InputConfig(), LoadEstimationConfig())
    t, raised = [], []
    for when, name, value in events(result):
        step = feed(pipeline, when, name, value)
        if step is not None:
            t.append(step.t)
            raised.append(pipeline.warning.raise_condition(CRITICAL, step.prediction))
    t = np.array(t)
    spells = [t[b] - t[a] for a, b in runs(np.array(raised))]
    truth = np.abs(np.interp(t, result.truth["t"], result.truth["ltr"]))
    t_limit = first_time(t, truth >= LIMIT)
    first = first_time(t, np.array(raised))
    lead = f"{t_limit - first:.2f} s" if math.isfinite(t_limit - first) else "-"
    return (f"  {label:36s} peak {truth.max():.2f}  spells of the critical raise "
            f"[s]: {' '.join(f'{d:.2f}' for d in spells) or '-':28s} first-raise lead {lead}")


def critical_runs(workers: int) -> None:
    """Print the critical raise spells on the loaded lane changes and fishhook sweep."""
    lift = smallest_lift_amplitude(PRESETS["paper_loaded"], 65.0 * KMH)
    jobs = [(f"fishhook {f:.2f} x lift nominal", ("fishhook", (lift * f, 65.0 * KMH, "fh")),
             {}, {}) for f in LIFT_FACTORS]
    for name, factors, changes in (("nominal", {}, {}),) + MISMATCH:
        jobs += [(f"{sc} {name}", (sc, ()), factors, changes)
                 for sc in ("lane_change_80", "lane_change_120")]
    with Pool(workers) as pool:
        for line in pool.map(critical_runs_job, jobs, chunksize=1):
            print(line, flush=True)


def sweep_plan_job(job: tuple) -> tuple[str, str, str, list[SweepRun]]:
    """Return the runs of one severity sweep on one truck (the limit search on its plant)."""
    plant, name, sweep_name = job
    vehicle, config = truck(plant, name)
    return plant, name, sweep_name, severity_sweep(sweep_name, vehicle, config)


def sweep_run_job(job: tuple) -> tuple:
    """One sweep run: simulate, run the shipped core, the lead rule and the held-steer forks."""
    plant, name, run, period, lead_period = job
    vehicle, config = truck(plant, name)
    pcfg, wcfg = PredictionConfig(), WarningConfig()
    scenario = run.scenario()
    result = simulate(scenario, vehicle, config=config)
    core = run_core(result, vehicle, prediction_config=pcfg, warning_config=wcfg)
    leads = leads_of(run, result, core, vehicle, config, lead_period, pcfg, wcfg)
    oracle = HeldSteerOracle(scenario, vehicle, config, horizon=pcfg.horizon,
                             limit=pcfg.ltr_limit)
    times = fork_window(result, period)
    if len(times) > MAX_FORKS:
        times = times[np.linspace(0, len(times) - 1, MAX_FORKS).round().astype(int)]
    row = compare(oracle.forks(result, times), core, wcfg.critical_time, wcfg.caution_time)
    return plant, name, run, leads, row


def _first(check) -> str:
    def cell(t: float) -> str:
        return f"{t:5.2f}" if math.isfinite(t) else "    -"

    return (f"{cell(check.first)} {cell(check.earliest)} {cell(check.due)} "
            f"{(check.reason or 'ok'):18s}")


def sweeps_table(plants: tuple[str, ...], names: tuple[str, ...], period: float,
                 lead_period: float, workers: int) -> None:
    """Print the severity sweeps per plant and truck.

    Each run's lead rule and held-steer figures, each sweep's summary (false / missed
    criticals, TTR error), lead-rule passes and monotonicity, and the totals per truck.
    """
    t0 = time.perf_counter()
    plan_jobs = [(plant, name, sw) for plant, name in trucks(plants) for sw in names]
    with Pool(workers) as pool:
        plans = pool.map(sweep_plan_job, plan_jobs, chunksize=1)
        jobs = [(plant, name, run, period, lead_period)
                for plant, name, _, runs in plans for run in runs]
        print(f"  {len(plans)} sweeps planned in {time.perf_counter() - t0:.0f} s; "
              f"{len(jobs)} runs ({workers} workers)", flush=True)
        done = pool.map(sweep_run_job, jobs, chunksize=1)
    print(f"  done in {time.perf_counter() - t0:.0f} s")
    tolerance = PredictionConfig().period
    print("  columns per level: first warning, first fork within the level's time (earliest),"
          " first within it less 0.1 s (due) [s], lead rule")
    totals: dict[tuple[str, str], list] = {}
    for plant, name, sweep_name, _ in plans:
        rows = [d for d in done if d[0] == plant and d[1] == name and d[2].sweep == sweep_name]
        print(f"  -- {plant} {name} {sweep_name}")
        for _, _, run, leads, row in rows:
            s = summary([row])
            print(f"  {run.label:28s} x{run.factor:4.2f} peak {leads.peak:4.2f} "
                  f"fCrit {100 * s['false_critical']:5.1f}% mCrit "
                  f"{100 * s['missed_critical']:5.1f}% | caution "
                  + _first(leads.checks["caution"]) + " | critical "
                  + _first(leads.checks["critical"]))
        s = summary([row for *_, row in rows])
        passes = sum(all(c.ok for c in lead.checks.values()) for *_, lead, _ in rows)
        mono = sweep_monotonicity([lead for *_, lead, _ in rows], tolerance)
        straddles = (min(lead.peak for *_, lead, _ in rows) < LIMIT
                     <= max(lead.peak for *_, lead, _ in rows))
        print(f"  sweep: {'straddles' if straddles else 'does NOT straddle'} {LIMIT}; "
              f"forks {s['forks']}, false crit {100 * s['false_critical']:.1f}%, missed crit "
              f"{100 * s['missed_critical']:.1f}%, false caut {100 * s['false_caution']:.1f}%, "
              f"missed caut {100 * s['missed_caution']:.1f}%, TTR err median "
              f"{s['error_median']:+.2f} s p90 {s['error_p90']:.2f} s; lead rule "
              f"{passes}/{len(rows)} runs; monotone caution "
              f"{'yes' if not mono['caution'] else 'NO: ' + '; '.join(mono['caution'])}, "
              "critical "
              f"{'yes' if not mono['critical'] else 'NO: ' + '; '.join(mono['critical'])}",
              flush=True)
        totals.setdefault((plant, name), []).extend(rows)
    for (plant, name), rows in totals.items():
        s = summary([row for *_, row in rows])
        passes = sum(all(c.ok for c in lead.checks.values()) for *_, lead, _ in rows)
        print(f"  == {plant} {name}: {len(rows)} runs, forks {s['forks']}, false crit "
              f"{100 * s['false_critical']:.1f}%, missed crit {100 * s['missed_critical']:.1f}%, "
              f"TTR err median {s['error_median']:+.2f} s p90 {s['error_p90']:.2f} s, lead rule "
              f"{passes}/{len(rows)}")


#: Time thresholds [s] at which ``--faithful`` states the leads of an oracle-faithful warning.
FAITHFUL_TIMES = (1.0, 1.2, 1.5, 2.0)


def faithful_job(job: tuple) -> str:
    """One loaded run: where a prediction equal to the held-steer oracle would warn."""
    label, spec, period, plant = job
    vehicle, config = truck(plant, LOADED[plant])
    scenario = make_scenario(*spec)
    result = simulate(scenario, vehicle, config=config)
    truth = result.truth
    t_limit = first_time(truth["t"], np.abs(truth["ltr"]) >= LIMIT)
    times = fork_window(result, period)
    if math.isfinite(t_limit):
        times = times[times < t_limit]
    forks = HeldSteerOracle(scenario, vehicle, config).forks(result, times)
    line = f"  {plant} {label:24s} peak |LTR| {np.max(np.abs(truth['ltr'])):.2f}"
    if math.isfinite(t_limit):
        leads = ", ".join(f"{c:.1f} s: {t_limit - first_within(forks, c):.2f} s"
                          for c in FAITHFUL_TIMES)
        return line + f", reaches {LIMIT} at {t_limit:.2f} s; lead at threshold {leads}"
    crossing = [f for f in forks if f.time_to_rollover is not None]
    if not crossing:
        return line + ", the oracle never crosses"
    soonest = min(crossing, key=lambda f: f.time_to_rollover)
    return line + (f", soonest oracle crossing {soonest.time_to_rollover:.2f} s ahead (fork "
                   f"at {soonest.t:.2f} s, held steer {math.degrees(soonest.steer):.1f} deg)")


#: The loaded truck of each plant (``--faithful``).
LOADED = {"ours": "paper_loaded", "commonroad": "commonroad_medium_truck"}


def faithful(period: float, workers: int, plants: tuple[str, ...] = ("ours",)) -> None:
    """Print the warnings of a prediction that agrees with the oracle exactly (loaded truck).

    For each run that reaches the limit (the loaded fishhook sweep): the lead before the
    plant's |LTR| reaches 0.9 of a level raised at the first fork whose oracle crosses within
    the threshold, for several thresholds. For the others: the soonest oracle crossing (such a
    prediction raises every level whose time threshold is above it).
    """
    jobs = []
    for plant in plants:
        vehicle, config = truck(plant, LOADED[plant])
        lift = smallest_lift_amplitude(vehicle, 65.0 * KMH, config)
        jobs += [(f"fishhook {f:.2f} x lift", ("fishhook", (lift * f, 65.0 * KMH, "fh")),
                  period, plant) for f in LIFT_FACTORS]
        jobs += [(name, spec, period, plant) for name, spec in (
            ("lane_change_80", ("lane_change_80", ())),
            ("lane_change_120", ("lane_change_120", ())),
            ("double_lane_change 80", ("double_lane_change", (80.0 * KMH,))))]
    with Pool(workers) as pool:
        for line in pool.map(faithful_job, jobs, chunksize=1):
            print(line, flush=True)


#: ``--counter-steer``: the plant of the counter-steer diagnosis (vehicle factors, plant
#: config) and the fishhook's amplitude as a multiple of that plant's smallest lifting one.
COUNTER_PLANT = ({"roll_moment_arm": 1.1}, {"relaxation_length": 0.6, "load_degression": 0.1})
COUNTER_FACTOR = 1.1


def counter_steer(start: float, end: float) -> None:
    """Print the learned quantities' share in the counter-steer's predicted crossing.

    The loaded truck configured nominal on a plant with tyre relaxation, milder load
    degression and a longer roll moment arm (:data:`COUNTER_PLANT`), the fishhook of
    :data:`COUNTER_FACTOR` times its smallest lifting amplitude; every 0.1 s from ``start`` to
    ``end`` [s]: the held plant's time to |LTR| 0.9, the shipped horizon's, and the same
    horizon (the predictor the pipeline used then) without the model residual, without the
    axle offsets, without both and with unit axle scales, and from the plant's true state.
    """
    configured = PRESETS["paper_loaded"]
    factors, changes = COUNTER_PLANT
    plant_vehicle, config = mismatched(configured, factors), PlantConfig(**changes)
    amplitude = COUNTER_FACTOR * smallest_lift_amplitude(plant_vehicle, 65.0 * KMH, config)
    scenario = fishhook(amplitude=amplitude, speed=65.0 * KMH, name="fishhook")
    result = simulate(scenario, plant_vehicle, config=config)
    truth = result.truth
    pipeline = RollPipeline(configured, EstimatorConfig(), PredictionConfig(), WarningConfig(),
                            InputConfig(), LoadEstimationConfig())
    oracle = HeldSteerOracle(scenario, plant_vehicle, config)
    instants = iter(np.arange(start, end + 1e-9, 0.1))
    due = next(instants, math.inf)
    print("  t [s]  est LTR | held plant | shipped | no residual | no offsets | neither, "
          "scale 1 | true state")
    for t, name, value in events(result):
        step = feed(pipeline, t, name, value)
        if (step is None or step.prediction is None or t < due
                or pipeline.estimator.model is None):  # just rebuilt by the load learner
            continue
        due = next(instants, math.inf)
        predictor, anchor = pipeline.predictor, pipeline.anchor
        x, p = pipeline.estimator.dynamic_state
        speed = pipeline.estimator.model.speed
        axles = anchor.characteristics()
        plain = tuple(dataclasses.replace(a, offset=0.0) for a in axles)
        bare = tuple(dataclasses.replace(a, scale=1.0) for a in plain)
        j = int(np.searchsorted(truth["t"], t))
        true_state = np.array([truth["vy"][j] / truth["speed"][j], truth["yaw_rate"][j],
                               truth["roll_rate"][j], truth["roll"][j]])
        cells = [_crossing(predictor.predict(x, p, speed, step.steer, residual=w, axles=a))
                 for w, a in ((None, axles), (anchor.residual, plain), (None, bare))]
        cells.append(_crossing(predictor.predict(true_state, np.eye(4) * 1e-8,
                                                 truth["speed"][j], truth["steer"][j])))
        held = oracle.fork(truth, j).time_to_rollover
        print(f"  {t:5.2f}  {step.prediction.ltr_now:+.2f} | "
              f"{'none' if held is None else f'{held:.2f}'} | {_crossing(step.prediction)} | "
              + " | ".join(cells), flush=True)


def _crossing(prediction) -> str:
    """Format a prediction's time to rollover [s], or 'none' with its peak |LTR|."""
    ttr = prediction.time_to_rollover
    return f"{ttr:.2f}" if ttr is not None else f"none ({abs(prediction.ltr_peak):.2f})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--soak-minutes", type=float, default=30.0)
    parser.add_argument("--oracle", action="store_true",
                        help="compare the prediction with the held-steer oracle only")
    parser.add_argument("--soak-only", choices=tuple(PRESETS),
                        help="only the soak, of this preset, with the shipped horizon")
    parser.add_argument("--critical-runs", action="store_true",
                        help="spells of the critical raise condition, loaded lane changes and "
                             "fishhooks")
    parser.add_argument("--attribution", action="store_true",
                        help="false criticals on mismatched plants, one cause at a time")
    parser.add_argument("--faithful", action="store_true",
                        help="where a prediction equal to the held-steer oracle would warn "
                             "(loaded fishhooks and lane changes)")
    parser.add_argument("--family", choices=("nominal", "mismatch", "all"), default="all")
    parser.add_argument("--plant", choices=PLANT_NAMES + ("both",), default="ours",
                        help="--oracle / --leads-only / --faithful / --sweeps: the truth plant "
                             "(ours: the presets on the project's plant; commonroad: the "
                             "CommonRoad medium truck configured with its linear equivalent)")
    parser.add_argument("--sweeps", nargs="?", const="all", metavar="NAME,...",
                        help="severity sweeps straddling |LTR| 0.9 (all, or some of "
                             f"{','.join(SWEEP_NAMES)}): lead rule, monotonicity and held-steer "
                             "figures per sweep")
    parser.add_argument("--lead-fork-period", type=float, default=0.05,
                        help="--sweeps: seconds between the lead rule's forks [s]")
    parser.add_argument("--fork-period", type=float, default=0.2,
                        help="seconds between forks of the plant [s]")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--leads-only", action="store_true",
                        help="only the fishhook lead times (shipped horizon, with --warm-up / "
                             "--[no-]learning)")
    parser.add_argument("--warm-up", type=float, default=0.0,
                        help="--oracle / --attribution / --leads-only: seconds of normal "
                             "driving before each manoeuvre (0: the filter starts with it) [s]")
    parser.add_argument("--counter-steer", nargs=2, type=float, metavar=("START", "END"),
                        help="the learned quantities' share in the predicted crossing of a "
                             "fishhook's counter-steer, from START to END [s] of the run")
    parser.add_argument("--learning", action=argparse.BooleanOptionalAction, default=None,
                        help="--oracle / --attribution / --leads-only: "
                             "load_estimation.enabled on / off (default: its default)")
    args = parser.parse_args(argv)
    seen = Seen(args.warm_up, args.learning)
    plants = plants_of(args.plant)
    if args.sweeps:
        names = SWEEP_NAMES if args.sweeps == "all" else tuple(args.sweeps.split(","))
        print(f"== severity sweeps on {', '.join(plants)} (forks every {args.fork_period} s, "
              f"lead rule every {args.lead_fork_period} s)")
        sweeps_table(plants, names, args.fork_period, args.lead_fork_period, args.workers)
        return 0
    if args.counter_steer:
        print("== a counter-steer's predicted crossing without each learned quantity "
              f"(plant {COUNTER_PLANT}, loaded fishhook {COUNTER_FACTOR} x lift)")
        counter_steer(*args.counter_steer)
        return 0
    if args.soak_only:
        print(f"== {args.soak_minutes:.0f} min of random normal driving")
        soak(args.soak_minutes, frictions=(PredictionConfig().friction,),
             presets=(args.soak_only,))
        return 0
    if args.leads_only:
        print(f"== fishhook lead times before the plant's |LTR| reaches 0.9 ({seen.label()})")
        sweep(seen, plants)
        return 0
    if args.critical_runs:
        print("== uninterrupted spells of the critical raise condition, loaded truck")
        critical_runs(args.workers)
        return 0
    if args.faithful:
        print(f"== a warning that agrees with the held-steer oracle, loaded truck (forks every "
              f"{args.fork_period} s)")
        faithful(args.fork_period, args.workers, plants)
        return 0
    if args.attribution:
        print(f"== false criticals on the loaded 1.1 x smallest-lift fishhook, by cause "
              f"({seen.label()})")
        attribution(args.workers, seen)
        return 0
    if args.oracle:
        print(f"== held-steer oracle ({seen.label()})")
        oracle_table(args.family, args.fork_period, args.workers, seen, plants)
        return 0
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
