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

from . import baselines
from .offline import run_core
from .vehicle import VehicleParams

ALTERNATIVES: tuple[str, ...] = ("kinematic", "quasi_static", "open_loop")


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
    imu_t = np.asarray(result.imu["t"], dtype=float)
    at = np.searchsorted(imu_t, run["t"][active])
    alternatives = {
        "kinematic": baselines.kinematic_roll(result),
        "quasi_static": baselines.quasi_static_roll(result, vehicle),
        "open_loop": baselines.open_loop_roll(result, vehicle),
    }
    out = {"filter_roll": rmse_deg(run["phi"][active], roll[active]),
           "filter_beta": rmse_deg(run["beta"][active], beta[active]),
           "active_fraction": float(active.mean())}
    for name, series in alternatives.items():
        out[name] = rmse_deg(series[at], roll[active])
    out["best_alternative"] = min(out[name] for name in ALTERNATIVES)
    return out
