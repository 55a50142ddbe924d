"""Run the core (estimator, predictor, warning logic) over a simulated or recorded run.

:func:`run_core` is the offline driver shared by the acceptance tests and the benchmarks: the
IMU samples drive the filter (one predict/update per IMU sample, ``dt`` from the IMU stamps),
the steering and speed are held from their latest samples at or before each IMU stamp, and
after every filter step the horizon prediction and the warning logic run on message time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .estimator import EstimatorConfig, RollEstimator
from .prediction import PredictionConfig, Predictor
from .vehicle import VehicleParams
from .warning import WarningConfig, WarningLogic

#: Seconds ahead of the ``ltr_ahead`` output (the prediction-quality figure of the issue).
AHEAD = 1.0
#: Low-pass time constant [s] of the finite-difference steering rate.
STEER_RATE_TIME_CONSTANT = 0.05

_FIELDS = ("beta", "r", "phi_dot", "phi", "phi_std", "ltr", "ltr_std", "ltr_peak", "t_peak",
           "time_to_rollover", "exceedance_probability", "ltr_ahead", "speed", "delta",
           "delta_rate")


def _held(times: np.ndarray, values: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Latest sample at or before each ``at`` (nan before the first sample)."""
    idx = np.searchsorted(times, at, side="right") - 1
    out = np.where(idx >= 0, values[np.clip(idx, 0, None)], math.nan)
    return out.astype(float)


def _steer_rate(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Low-pass filtered finite-difference rate [unit/s] at each steering sample."""
    rate = np.zeros(len(times))
    for i in range(1, len(times)):
        dt = times[i] - times[i - 1]
        raw = (values[i] - values[i - 1]) / dt
        rate[i] = rate[i - 1] + dt / (dt + STEER_RATE_TIME_CONSTANT) * (raw - rate[i - 1])
    return rate


def run_core(result: Any, vehicle: VehicleParams,
             estimator_config: EstimatorConfig | None = None,
             prediction_config: PredictionConfig | None = None,
             warning_config: WarningConfig | None = None) -> dict[str, np.ndarray]:
    """Estimate, predict and warn over a :class:`roll_predictor.plant.SimulationResult`.

    Args:
        result: anything with ``imu`` (``t``, ``gyro_x``, ``gyro_z``, ``acc_y``, ...),
            ``steering`` (``t``, ``angle`` road-wheel [rad]) and ``speed_sensor`` (``t``,
            ``speed`` [m/s]) mappings of arrays; ``truth`` (``t``, ``ltr``, ``roll``) is
            resampled onto the IMU stamps when present.
        vehicle: the vehicle the filter and predictor assume.

    Returns:
        Arrays on the IMU stamps ``t`` [s]: ``active`` (bool), the estimate ``beta``, ``r``,
        ``phi_dot``, ``phi`` and ``phi_std``; the prediction ``ltr``, ``ltr_std`` (now),
        ``ltr_peak``, ``t_peak``, ``time_to_rollover`` (nan: no crossing),
        ``exceedance_probability``, ``ltr_ahead`` (predicted mean LTR :data:`AHEAD` s ahead);
        the held inputs ``speed``, ``delta``, ``delta_rate``; ``level`` (int); and, with a
        truth, ``truth_ltr`` and ``truth_roll``. Inactive steps hold nan (level 0 logic input
        None).
    """
    estimator = RollEstimator(vehicle, estimator_config or EstimatorConfig())
    predictor = Predictor(vehicle, prediction_config or PredictionConfig(),
                          noise=estimator.config.noise)
    warning = WarningLogic(warning_config or WarningConfig())
    imu, steering, speed_sensor = result.imu, result.steering, result.speed_sensor
    t = np.asarray(imu["t"], dtype=float)
    st, sv = np.asarray(steering["t"], dtype=float), np.asarray(steering["angle"], dtype=float)
    delta = _held(st, sv, t)
    delta_rate = _held(st, _steer_rate(st, sv), t)
    speed = _held(np.asarray(speed_sensor["t"], dtype=float),
                  np.asarray(speed_sensor["speed"], dtype=float), t)
    channels = {"yaw_rate": np.asarray(imu["gyro_z"], dtype=float),
                "roll_rate": np.asarray(imu["gyro_x"], dtype=float),
                "lateral_accel": np.asarray(imu["acc_y"], dtype=float)}
    out = {name: np.full(len(t), math.nan) for name in _FIELDS}
    out.update(t=t, speed=speed, delta=delta, delta_rate=delta_rate,
               active=np.zeros(len(t), dtype=bool), level=np.zeros(len(t), dtype=int))
    for i in range(len(t)):
        pred = None
        if i > 0 and math.isfinite(delta[i]) and math.isfinite(speed[i]):
            if estimator.predict(t[i] - t[i - 1], speed[i], delta[i]):
                estimator.update({k: float(v[i]) for k, v in channels.items()})
                pred = predictor.predict(estimator.state, estimator.covariance, speed[i],
                                         delta[i], delta_rate[i])
                _record(out, i, estimator, pred)
        out["level"][i] = warning.update(float(t[i]), pred)
    truth = getattr(result, "truth", None)
    if truth is not None:
        for name in ("ltr", "roll"):
            out[f"truth_{name}"] = np.interp(t, truth["t"], truth[name])
    return out


def _record(out: dict[str, np.ndarray], i: int, estimator: RollEstimator, pred: Any) -> None:
    x, p = estimator.state, estimator.covariance
    out["active"][i] = True
    out["beta"][i], out["r"][i], out["phi_dot"][i], out["phi"][i] = x
    out["phi_std"][i] = math.sqrt(max(p[3, 3], 0.0))
    out["ltr"][i], out["ltr_std"][i] = pred.ltr_now, pred.ltr_now_std
    out["ltr_peak"][i], out["t_peak"][i] = pred.ltr_peak, pred.t_peak
    ttr = pred.time_to_rollover
    out["time_to_rollover"][i] = math.nan if ttr is None else ttr
    out["exceedance_probability"][i] = pred.exceedance_probability
    out["ltr_ahead"][i] = pred.ltr_at(AHEAD)


def first_time(t: np.ndarray, condition: np.ndarray) -> float:
    """First ``t`` where ``condition`` holds, nan if never."""
    idx = np.flatnonzero(condition)
    return float(t[idx[0]]) if idx.size else math.nan


def lead_times(run: dict[str, np.ndarray], ltr_limit: float = 0.9) -> dict[str, float]:
    """Warning lead times [s] before the truth |LTR| first reaches ``ltr_limit``.

    Returns ``t_limit`` (nan if never reached) and ``caution``/``critical`` lead times: the
    limit time minus the first time the level reached caution/critical at or before it (nan
    when there was none before the limit).
    """
    t = run["t"]
    t_limit = first_time(t, np.abs(run["truth_ltr"]) >= ltr_limit)
    leads = {"t_limit": t_limit}
    for name, level in (("caution", 1), ("critical", 2)):
        t_warn = first_time(t, (run["level"] >= level) & (t <= t_limit))
        leads[name] = t_limit - t_warn
    return leads
