"""Identify a truck's model parameters from recorded steering, IMU and speed (no rclpy).

What the sensors can identify, with the rest fixed from a preset or given values:

* front and rear cornering stiffness from the yaw-rate and lateral-acceleration response to
  steering;
* roll stiffness, roll damping and the roll moment arm from the roll response (roll-rate gyro,
  and the lateral specific force through its ``g sin(phi)`` term);
* from a standstill segment, the lateral accelerometer offset / IMU mounting roll (one number
  seen two ways: they cannot be told apart from each other, nor from road bank) and the gyro
  offsets.

Method: output-error least squares on the exact ZOH discretisation of the 3-DOF model
(:mod:`.model`, :mod:`.discrete`), per speed bin because of the model's ``1/V`` terms, with the
IMU channels predicted by the mounting model of :mod:`.measurement` linearised at the
straight-ahead state (exact to first order in ``phi``: the neglected ``1 - cos(phi)`` terms are
below 0.002 m/s² at 2.5 deg of roll and 1.5 m/s²). The response is linear in the steering
offset, the sensor biases and each segment's initial state, so these nuisance parameters are
solved by linear least squares inside every residual evaluation (variable projection) and only
the vehicle parameters go to :func:`scipy.optimize.least_squares`, as log-multipliers of their
base values. Channels are weighted by the inverse residual RMS of a first pass.

Two terms beyond the constant-speed 3-DOF model are kept in the fit, because on a truck with
near-neutral steer they dominate the yaw error of ordinary driving (13 % RMS on the loaded
Table 1 truck on the truth plant with linear tyres, 0.5 % without them): the kinematic
``m V' beta`` of the lateral equation and the longitudinal load transfer, which moves axle load
and so cornering stiffness between the axles while braking or accelerating (``eta``, a nuisance
parameter [m], fitted alongside; see :func:`continuous_batch`). ``V'`` comes from the smoothed
speed signal.

Segments: runs with the measured speed at least ``min_speed`` for ``min_segment`` seconds; a
segment enters the fit only if its excitation (standard deviation of ``V gyro_z``, a lateral
acceleration proxy [m/s²]) reaches ``min_excitation``. 95 % intervals come from the Jacobian at
the optimum (Gauss-Newton covariance scaled by the residual variance and by the residuals'
integrated autocorrelation time, since model error makes them coloured). A parameter is declared
unidentifiable, and left at its base value, when the data lack excitation, when its relative
95 % half-width exceeds ``max_relative_ci`` or when it ends at a search bound; the worst one is
fixed and the rest refitted until every remaining parameter is identifiable.

Modules: :mod:`.config` (settings), :mod:`.recording` (reading, segments, standstill, the fit
grid), :mod:`.fit` (the output-error fit), :mod:`.roll_gradient` (quasi-steady turns) and
:mod:`.report` (results and the printed report); this module runs them in order.

May import: roll_predictor.model, roll_predictor.estimation, roll_predictor.ranges,
roll_predictor.inputs, roll_predictor.pipeline, roll_predictor.bag, roll_predictor.plant
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping, Sequence

from ..model.vehicle import FIELD_NAMES, VehicleParams, from_overrides
from .config import IMU_FIELD, Z95, IdentifyConfig
from .fit import (
    continuous_batch,
    fill_result,
    fit_vehicle,
    simulate_responses,
    unexcited,
    verdicts,
)
from .recording import (
    Recording,
    Segment,
    StandstillEstimate,
    as_recording,
    find_segments,
    forward_acceleration,
    load_recording,
    moving_average,
    resample,
    standstill_offsets,
)
from .report import FitTrace, IdentificationResult, ParameterEstimate, RollGradientFit
from .roll_gradient import apply_roll_gradient, fit_roll_gradient
from .statistics import autocorrelation_time

__all__ = [
    "IMU_FIELD", "Z95", "FitTrace", "IdentificationResult", "IdentifyConfig", "ParameterEstimate",
    "Recording", "RollGradientFit", "Segment", "StandstillEstimate", "as_recording",
    "autocorrelation_time", "continuous_batch", "find_segments", "fit_roll_gradient",
    "forward_acceleration", "identify", "load_recording", "moving_average", "parse_assignments",
    "simulate_responses", "standstill_offsets",
]


def parse_assignments(items: Sequence[str]) -> dict[str, float]:
    """Parse ``NAME=VALUE`` strings (``--fix``) into ``{field: value}``; ``ValueError`` if bad."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in FIELD_NAMES:
            raise ValueError(f"--fix {item!r}: expected NAME=VALUE with NAME one of "
                             f"{list(FIELD_NAMES)}")
        try:
            out[name] = float(value)
        except ValueError:
            raise ValueError(f"--fix {item!r}: {value!r} is not a number") from None
    return out


def identify(recordings: Sequence[Any], base: VehicleParams,
             config: IdentifyConfig = IdentifyConfig(),
             fixed: Mapping[str, float] | None = None,
             names: Sequence[str] | None = None) -> IdentificationResult:
    """Fit the vehicle parameters the recordings can identify; keep the rest at ``base``.

    Args:
        recordings: runs (see :func:`as_recording`), e.g. SimulationResults or CSV dictionaries.
        base: vehicle supplying the fixed parameters and the starting values.
        config: fit settings.
        fixed: ``{field: value}`` given by the user: applied to ``base`` and not fitted.
        names: display names of the recordings (default ``run0``, ``run1``...).
    """
    fixed = dict(fixed or {})
    base = from_overrides(base, fixed)
    recs = [as_recording(r, names[i] if names else f"run{i}") for i, r in enumerate(recordings)]
    if not recs:
        raise ValueError("identify needs at least one recording")
    free = [n for n in config.fit if n not in fixed]
    segments = [s for i, r in enumerate(recs) for s in find_segments(r, i, config)]
    standstill = [s for i, r in enumerate(recs) for s in standstill_offsets(r, i, config)]
    result = IdentificationResult(base, base, [], fixed, segments, standstill,
                                  recordings=[r.name for r in recs])
    used = [resample(recs[s.recording], s, config) for s in segments if s.used]
    gradient = fit_roll_gradient(recs, standstill, config)
    if not used:
        result.parameters = unexcited(base, free, segments, config)
        apply_roll_gradient(result, gradient, config)
        return result
    dropped: list[ParameterEstimate] = []
    start: dict[str, float] = {}
    while True:
        fit = fit_vehicle(base, free, used, len(recs), config, start)
        start = dict(zip(free + ["eta"], fit.theta))
        estimates = verdicts(fit, config)
        bad = [p for p in estimates if not p.identifiable]
        if not bad:
            break
        worst = max(bad, key=lambda p: p.relative_half_width if math.isfinite(
            p.relative_half_width) else math.inf)
        dropped.append(replace(worst, value=math.nan, lower=math.nan, upper=math.nan))
        free = [n for n in free if n != worst.name]
    fill_result(result, fit, estimates, dropped, used)
    apply_roll_gradient(result, gradient, config)
    return result
