"""Run the shipped core (:class:`roll_predictor.pipeline.RollPipeline`) over recorded samples.

:func:`run_core` is the offline driver shared by the acceptance tests, the benchmarks and the
fast replay: the samples of a simulated or recorded run are merged into one stream in time order
(steering and speed before an IMU sample with the same stamp, as a vehicle bus delivers them)
and fed to the same pipeline the ROS node runs, so what is evaluated offline is what ships.
"""

from __future__ import annotations

import heapq
import math
from typing import Any, Iterator

import numpy as np

from .estimation.estimator import EstimatorConfig
from .inputs import InputConfig
from .learning.settings import LoadEstimationConfig
from .model.vehicle import VehicleParams
from .pipeline import RollPipeline, StepResult
from .prediction.horizon import PredictionConfig
from .prediction.warning import WarningConfig

#: Seconds ahead of the ``ltr_ahead`` output (the prediction-quality figure).
AHEAD = 1.0
#: Order of inputs that share a stamp: held inputs first, then the IMU step.
_ORDER = {"steering": 0, "speed": 1, "imu": 2}

_FIELDS = ("beta", "r", "phi_dot", "phi", "phi_std", "ay", "ltr", "ltr_std", "ltr_peak",
           "t_peak", "time_to_rollover", "exceedance_probability", "ltr_ahead", "speed",
           "delta", "nis", "accel_bias", "model_blend", "bank", "roll_gravity")


def events(result: Any) -> Iterator[tuple[float, str, Any]]:
    """Yield the samples of ``result`` as ``(t, input, value)`` in time order.

    ``value`` is the road-wheel angle [rad] for ``steering``, the speed [m/s] for ``speed``
    and ``(angular_velocity (3,), linear_acceleration (3,))`` in the IMU frame for ``imu``.
    """
    imu, steering, speed = result.imu, result.steering, result.speed_sensor
    omega = np.column_stack([imu["gyro_x"], imu["gyro_y"], imu["gyro_z"]])
    acc = np.column_stack([imu["acc_x"], imu["acc_y"], imu["acc_z"]])
    streams = [
        ((float(t), _ORDER["steering"], "steering", float(v))
         for t, v in zip(steering["t"], steering["angle"])),
        ((float(t), _ORDER["speed"], "speed", float(v))
         for t, v in zip(speed["t"], speed["speed"])),
        ((float(t), _ORDER["imu"], "imu", (omega[i], acc[i])) for i, t in enumerate(imu["t"])),
    ]
    for t, _, name, value in heapq.merge(*streams, key=lambda e: (e[0], e[1])):
        yield t, name, value


def feed(pipeline: RollPipeline, t: float, name: str, value: Any) -> StepResult | None:
    """Give one sample to the pipeline; returns the step result for an IMU sample."""
    if name == "steering":
        pipeline.on_steering(t, value)
    elif name == "speed":
        pipeline.on_speed(t, value)
    else:
        return pipeline.on_imu(t, *value)
    return None


def run_core(result: Any, vehicle: VehicleParams,
             estimator_config: EstimatorConfig | None = None,
             prediction_config: PredictionConfig | None = None,
             warning_config: WarningConfig | None = None,
             input_config: InputConfig | None = None,
             load_estimation_config: LoadEstimationConfig | None = None
             ) -> dict[str, np.ndarray]:
    """Estimate, predict and warn over a run with the pipeline the node uses.

    Args:
        result: anything with ``imu`` (``t``, ``gyro_x/y/z`` [rad/s], ``acc_x/y/z`` [m/s²]),
            ``steering`` (``t``, ``angle`` [rad]) and ``speed_sensor`` (``t``, ``speed``
            [m/s]) mappings of arrays, e.g. a :class:`roll_predictor.plant.SimulationResult`;
            ``truth`` (``t``, ``ltr``, ``roll``) is resampled onto the steps when present.
        vehicle: the vehicle the filter and predictor assume (at the start, with load
            estimation enabled in ``load_estimation_config``).

    Returns:
        Arrays, one entry per filter step (IMU sample not dropped), at ``t`` [s]: ``active``
        (bool), the estimate ``beta``, ``r``, ``phi_dot``, ``phi``, ``phi_std``, ``ay`` and the
        lateral accelerometer bias state ``accel_bias`` [m/s²], the share ``model_blend`` of
        the 3-DOF model (0: kinematic low-speed model), the road bank ``bank`` and the
        gravity-referenced roll ``roll_gravity = phi + bank`` [rad]; the
        prediction ``ltr``, ``ltr_std`` (now), ``ltr_peak``, ``t_peak``, ``time_to_rollover``
        (nan: no crossing), ``exceedance_probability``, ``ltr_ahead`` (predicted mean LTR
        :data:`AHEAD` s ahead); the held inputs ``speed``, ``delta``; ``nis``; ``level``
        (int); ``roll_moment_arm`` [m] and ``roll_moment_arm_std`` [m] (the online estimate,
        or the configured value and nan when load estimation is disabled, on every step);
        and, with a truth, ``truth_ltr`` and ``truth_roll``. Inactive steps hold nan.
    """
    pipeline = RollPipeline(vehicle, estimator_config or EstimatorConfig(),
                            prediction_config or PredictionConfig(),
                            warning_config or WarningConfig(), input_config or InputConfig(),
                            load_estimation_config or LoadEstimationConfig())
    steps = [step for t, name, value in events(result)
             if (step := feed(pipeline, t, name, value)) is not None]
    out = collect(steps)
    truth = getattr(result, "truth", None)
    if truth is not None:
        for name in ("ltr", "roll"):
            out[f"truth_{name}"] = np.interp(out["t"], truth["t"], truth[name])
    return out


def collect(steps: list[StepResult]) -> dict[str, np.ndarray]:
    """Arrays of the step results (see :func:`run_core`)."""
    n = len(steps)
    out = {name: np.full(n, math.nan) for name in _FIELDS}
    out.update(t=np.array([s.t for s in steps], dtype=float),
               active=np.array([s.active for s in steps], dtype=bool),
               level=np.array([s.warning_level for s in steps], dtype=int),
               roll_moment_arm=np.array([s.roll_moment_arm for s in steps], dtype=float),
               roll_moment_arm_std=np.array([s.roll_moment_arm_std for s in steps],
                                            dtype=float))
    for i, step in enumerate(steps):
        out["speed"][i], out["delta"][i] = step.speed, step.steer
        if step.active:
            _record(out, i, step)
    return out


def _record(out: dict[str, np.ndarray], i: int, step: StepResult) -> None:
    pred = step.prediction
    out["beta"][i], out["r"][i], out["phi_dot"][i], out["phi"][i] = step.state
    out["phi_std"][i] = math.sqrt(max(step.covariance[3, 3], 0.0))
    out["ay"][i], out["nis"][i] = step.ay, step.nis
    out["accel_bias"][i], out["model_blend"][i] = step.accel_bias, step.model_blend
    out["bank"][i], out["roll_gravity"][i] = step.bank, step.roll_gravity
    if pred is None:  # active below the prediction's minimum speed
        return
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
