"""Accuracy of the shipped estimate against a simulated truth, and against the alternatives.

Shared by the estimator acceptance tests and ``benchmarks/bench_estimator.py`` so both measure
the same thing: the pipeline (:func:`roll_predictor.offline.run_core`) over a plant run, RMSE of
roll and side slip on the active filter steps, and the same RMSE for the alternatives of
:mod:`roll_predictor.baselines` on the same steps. Angles in rad, RMSE reported in degrees.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..learning.settings import LoadEstimationConfig
from ..model.vehicle import VehicleParams
from ..offline import run_core
from . import baselines

ALTERNATIVES: tuple[str, ...] = ("kinematic", "calibrated_kinematic", "quasi_static",
                                  "open_loop")
#: True speed [m/s] above which the truck counts as moving (the estimate should be active).
MOVING_SPEED = 0.2
#: Seconds after each start of the estimate before :func:`case_accuracy` checks its steps.
SETTLE_AFTER_START = 3.0
#: Load estimation off: the correctly configured reference has nothing to learn.
LEARNING_OFF = LoadEstimationConfig(enabled=False)


def rmse_deg(estimate: np.ndarray, truth: np.ndarray) -> float:
    """Root-mean-square error [deg] of two angle arrays [rad] (NaN entries skipped)."""
    err = np.asarray(estimate, dtype=float) - np.asarray(truth, dtype=float)
    err = err[np.isfinite(err)]
    return math.degrees(float(np.sqrt(np.mean(err ** 2)))) if err.size else math.nan


def roll_accuracy(result: Any, vehicle: VehicleParams, **configs: Any) -> dict[str, float]:
    """Roll and side-slip RMSE [deg] of the filter and roll RMSE of the alternatives.

    ``configs`` are passed to :func:`run_core` (estimator_config=..., etc.).
    """
    run = run_core(result, vehicle, **configs)
    truth = result.truth
    roll = np.interp(run["t"], truth["t"], truth["roll"])
    beta = np.interp(run["t"], truth["t"], truth["beta"])
    active = run["active"]
    at = np.searchsorted(np.asarray(result.imu["t"], dtype=float), run["t"][active])
    out = {"filter_roll": rmse_deg(run["phi"][active], roll[active]),
           "filter_beta": rmse_deg(run["beta"][active], beta[active]),
           "active_fraction": float(active.mean())}
    for name, series in alternatives(result, vehicle, run).items():
        out[name] = rmse_deg(series[at], roll[active])
    out["best_alternative"] = min(out[name] for name in ALTERNATIVES)
    return out


def alternatives(result: Any, vehicle: VehicleParams, run: dict[str, np.ndarray]
                 ) -> dict[str, np.ndarray]:
    """Roll [rad] of each of :data:`ALTERNATIVES` at the IMU stamps of ``result``.

    ``run`` (:func:`run_core` output over ``result``) gives the filter's accelerometer-bias
    state for the calibrated kinematic estimate when the run has no standstill.
    """
    imu_t = np.asarray(result.imu["t"], dtype=float)
    bias = np.full(imu_t.shape, math.nan)
    bias[np.searchsorted(imu_t, run["t"])] = run["accel_bias"]
    return {
        "kinematic": baselines.kinematic_roll(result),
        "calibrated_kinematic": baselines.calibrated_kinematic_roll(result, bias),
        "quasi_static": baselines.quasi_static_roll(result, vehicle),
        "open_loop": baselines.open_loop_roll(result, vehicle),
    }


def case_accuracy(case: Any, configured: VehicleParams, seed: int = 0,
                  result: Any = None, correct: dict[str, np.ndarray] | None = None,
                  run: dict[str, np.ndarray] | None = None, **configs: Any) -> dict[str, float]:
    """Roll RMSE [deg] of one mismatch case (:class:`roll_predictor.plant.mismatch.MismatchCase`).

    The filter is configured with ``configured`` (and ``configs`` for :func:`run_core`); the
    reference is the same filter configured with the plant's own vehicle (``correct``, load
    estimation off: nothing to learn). Errors count from ``case.since`` on, on the steps where
    the truck moves (true speed > :data:`MOVING_SPEED`) and the estimate is active, against
    the roll of the body the IMU is on (frame roll plus, with a cab, the cab's roll; also
    ``filter_frame``: the filter against the frame roll alone). ``active_moving`` is the
    share of moving steps with an active estimate (whole run), ``max_step`` [deg] the largest
    change of the published roll between consecutive active steps (from
    :data:`SETTLE_AFTER_START` s after each start of the estimate: its first updates move it
    from the level-road start). ``result`` (the case's simulation for ``seed``),
    ``correct`` (the correctly configured run over it) and ``run`` (the run to score) may be
    given to compare several configurations on one simulation.
    """
    if result is None:
        from . import simulate
        result = simulate(case.scenario, case.plant, seed=seed, cab=case.cab)
    if run is None:
        run = run_core(result, configured, **configs)
    if correct is None:
        correct = run_core(result, case.plant, **{**configs,
                                                  "load_estimation_config": LEARNING_OFF})
    truth = result.truth
    frame = np.interp(run["t"], truth["t"], truth["roll"])
    body = frame + np.interp(run["t"], truth["t"], truth["cab_roll"])
    moving = np.interp(run["t"], truth["t"], truth["speed"]) > MOVING_SPEED
    counted = moving & run["active"] & (run["t"] >= case.since)
    at = np.searchsorted(np.asarray(result.imu["t"], dtype=float), run["t"][counted])
    out = {"filter": rmse_deg(run["phi"][counted], body[counted]),
           "filter_frame": rmse_deg(run["phi"][counted], frame[counted]),
           "correct": rmse_deg(correct["phi"][counted], body[counted]),
           "active_moving": float(run["active"][moving].mean()) if moving.any() else math.nan,
           "max_step": _max_step(run)}
    for name, series in alternatives(result, configured, run).items():
        out[name] = rmse_deg(series[at], body[counted])
    return out


def _max_step(run: dict[str, np.ndarray]) -> float:
    """Largest |change| [deg] of the roll estimate between consecutive settled active steps."""
    t, active = run["t"], run["active"]
    starts = t[np.flatnonzero(active & ~np.r_[False, active[:-1]])]
    last_start = starts[np.clip(np.searchsorted(starts, t, side="right") - 1, 0, None)] \
        if starts.size else np.full(t.shape, np.inf)
    settled = active & (t - last_start >= SETTLE_AFTER_START)
    both = settled[1:] & settled[:-1]
    steps = np.abs(np.diff(run["phi"]))[both]
    return math.degrees(float(steps.max())) if steps.size else 0.0


def recording_accuracy(result: Any, configs: Any) -> dict[str, float]:
    """RMSE [deg] on a recording replica (:mod:`roll_predictor.plant.replica`), whole run.

    The pipeline of ``configs`` (:class:`roll_predictor.configs.Configs`, e.g. from a params
    YAML) runs from a cold start; errors count on the steps where the truck moves and the
    estimate is active. ``gravity``: the published ``roll_gravity`` (``~/state``'s orientation)
    against the roll of the IMU's body relative to the gravity-aligned frame (what an INS in
    the cab shows); ``body``: the body roll ``phi`` against frame plus cab roll relative to the
    road; ``bank``: the bank estimate against the road bank; ``calibrated_kinematic``: the
    kinematic roll ``asin((acc_y - V gyro_z) / g)`` (0.3 s low-pass, the speed as stamped)
    calibrated after the fact, i.e. with the constant offset that minimises its error against
    the INS; ``mean_gravity``: the mean gravity-referenced error; ``roll_moment_arm``: the
    learned (or configured) h_s at the end [m].
    """
    from ..offline import collect, events, feed

    pipeline = configs.pipeline()
    run = collect([step for t, name, value in events(result)
                   if (step := feed(pipeline, t, name, value)) is not None])
    truth, t = result.truth, run["t"]
    at = {name: np.interp(t, truth["t"], truth[name])
          for name in ("roll_gravity", "body_roll", "bank", "speed")}
    moving = at["speed"] > MOVING_SPEED
    counted = moving & run["active"]
    reference = at["roll_gravity"][counted]
    imu_at = np.searchsorted(np.asarray(result.imu["t"], dtype=float), t[counted])
    kinematic = baselines.kinematic_roll(result)[imu_at]
    kinematic = kinematic - float(np.mean(kinematic - reference))
    error = run["roll_gravity"][counted] - reference
    return {"gravity": rmse_deg(run["roll_gravity"][counted], reference),
            "body": rmse_deg(run["phi"][counted], at["body_roll"][counted]),
            "bank": rmse_deg(run["bank"][counted], at["bank"][counted]),
            "calibrated_kinematic": rmse_deg(kinematic, reference),
            "mean_gravity": math.degrees(float(np.mean(error))),
            "active_moving": float(run["active"][moving].mean()),
            "roll_moment_arm": float(run["roll_moment_arm"][-1])}
