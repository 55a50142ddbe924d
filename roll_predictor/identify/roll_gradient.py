"""The steady-state roll gradient from quasi-steady turns, and its use for the roll parameters."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

import numpy as np
from scipy.stats import t as student_t

from ..model.vehicle import GRAVITY
from .config import Z95, IdentifyConfig
from .recording import (
    Recording,
    StandstillEstimate,
    moving_average,
    speed_at,
    time_runs,
)
from .report import IdentificationResult, RollGradientFit
from .statistics import autocorrelation_time


def _turn_rows(rec: Recording, offsets: Sequence[StandstillEstimate], config: IdentifyConfig
               ) -> list[dict[str, np.ndarray]]:
    """Per moving run of ``rec``: quasi-steady ``a = V gyro_z``, ``acc_y - a``, integrated roll."""
    t = rec.imu["t"]
    inside = (t >= rec.speed["t"][0]) & (t <= rec.speed["t"][-1])
    speed = speed_at(rec, t)
    gz0 = float(np.mean([s.gyro_z_offset for s in offsets])) if offsets else 0.0
    gx0 = float(np.mean([s.gyro_x_offset for s in offsets])) if offsets else 0.0
    runs = []
    for i0, i1 in time_runs(t, inside & (speed >= config.turn_min_speed), config.max_gap,
                            config.turn_min_duration):
        tt = t[i0:i1]
        a = moving_average(tt, speed[i0:i1] * (rec.imu["gyro_z"][i0:i1] - gz0),
                           config.turn_smoothing)
        y = moving_average(tt, rec.imu["acc_y"][i0:i1], config.turn_smoothing) - a
        rate = rec.imu["gyro_x"][i0:i1] - gx0
        roll = np.r_[0.0, np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(tt))]
        steady = np.abs(np.gradient(a, tt)) <= config.turn_max_jerk
        runs.append({"t": tt[steady] - tt[0], "a": a[steady], "y": y[steady],
                     "roll": moving_average(tt, roll, config.turn_smoothing)[steady],
                     "speed": speed[i0:i1][steady], "dt": np.full(steady.sum(),
                                                                  float(np.median(np.diff(tt))))})
    return runs


def _line_fit(y: np.ndarray, x: np.ndarray, max_lag: int) -> tuple[float, float]:
    """Least-squares slope of column 0 of ``x`` and its std (coloured residuals allowed)."""
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ coef
    dof = max(len(y) - x.shape[1], 1)
    cov = np.linalg.pinv(x.T @ x) * float(resid @ resid) / dof
    tau = autocorrelation_time(resid, max_lag)
    return float(coef[0]), float(math.sqrt(max(cov[0, 0] * tau, 0.0)))


def _turn_blocks(runs: Sequence[dict[str, np.ndarray]], threshold: float, gap: float
                 ) -> np.ndarray:
    """Per sample of the concatenated ``runs``: the index of its turn, or -1 in a run with none.

    A turn is a stretch of ``|a| >= threshold`` [m/s²] with no pause longer than ``gap`` [s]
    (in the run's time); every other sample of a run belongs to the turn nearest in time.
    """
    blocks, count = [], 0
    for run in runs:
        t = run["t"]
        turning = np.flatnonzero(np.abs(run["a"]) >= threshold)
        if turning.size == 0:
            blocks.append(np.full(t.size, -1))
            continue
        starts = np.r_[0, np.flatnonzero(np.diff(t[turning]) > gap) + 1]
        centres = np.array([t[turning[i:j]].mean()
                            for i, j in zip(starts, np.r_[starts[1:], turning.size])])
        blocks.append(count + np.argmin(np.abs(t[:, None] - centres[None, :]), axis=1))
        count += centres.size
    return np.concatenate(blocks)


def _turn_jackknife(y: np.ndarray, x: np.ndarray, blocks: np.ndarray) -> tuple[float, int]:
    """Std of the slope (column 0 of ``x``) from leaving one turn out at a time, and the turns.

    The road's bank moves with the distance travelled, so each turn samples it once: the
    spread of the slope between turns is what the ground does to it, which the residuals'
    autocorrelation within a turn does not see. The std is scaled so that ``Z95`` times it is
    Student's 95 % half-width for that many turns (wide for few); nan with fewer than three.
    """
    turns = int(blocks.max()) + 1 if blocks.size else 0
    if turns < 3:
        return math.nan, turns
    slopes = np.array([np.linalg.lstsq(x[blocks != k], y[blocks != k], rcond=None)[0][0]
                       for k in range(turns)])
    std = math.sqrt((turns - 1) / turns * float(np.sum((slopes - slopes.mean()) ** 2)))
    return std * float(student_t.ppf(0.975, turns - 1)) / Z95, turns


def fit_roll_gradient(recs: Sequence[Recording], standstill: Sequence[StandstillEstimate],
                      config: IdentifyConfig) -> RollGradientFit:
    """Fit the roll gradient from the quasi-steady parts of every moving run (class doc)."""
    runs = [(i, run) for i, rec in enumerate(recs)
            for run in _turn_rows(rec, [s for s in standstill if s.recording == i], config)]
    runs = [(i, run) for i, run in runs if run["a"].size >= 2]
    if not runs:
        return RollGradientFit(math.nan, math.nan, math.nan, math.nan, 0.0, math.nan, math.nan,
                               (math.nan, math.nan),
                               f"no moving run of >= {config.turn_min_duration:g} s at >= "
                               f"{config.turn_min_speed:g} m/s")
    a = np.concatenate([run["a"] for _, run in runs])
    speed = np.concatenate([run["speed"] for _, run in runs])
    duration = float(sum(run["dt"].sum() for _, run in runs))
    excitation = float(np.std(a))
    dt = float(np.median(np.concatenate([run["dt"] for _, run in runs])))
    lag = max(1, int(5.0 * config.turn_smoothing / dt))
    rec_ids = sorted({i for i, _ in runs})
    offsets = np.column_stack([np.concatenate([np.full(run["a"].size, float(i == j))
                                               for i, run in runs]) for j in rec_ids])
    y, x = np.concatenate([run["y"] for _, run in runs]), np.column_stack([a, offsets])
    slope, slope_std = _line_fit(y, x, lag)
    blocks = _turn_blocks([run for _, run in runs], config.turn_min_excitation,
                          2.0 * config.turn_smoothing)
    terrain_std, turns = _turn_jackknife(y, x, blocks)
    by_turns = terrain_std > slope_std
    value, std = slope / GRAVITY, max(slope_std, np.nan_to_num(terrain_std)) / GRAVITY
    gyro_value = gyro_std = math.nan
    if config.mounting.has_roll_rate:
        per_run = [np.concatenate([np.c_[np.ones(r["a"].size), r["t"]] if k == m
                                   else np.zeros((r["a"].size, 2))
                                   for m, (_, r) in enumerate(runs)]) for k in range(len(runs))]
        gyro_value, gyro_std = _line_fit(np.concatenate([run["roll"] for _, run in runs]),
                                         np.column_stack([a, *per_run]), lag)
    reason = ""
    if duration < config.turn_min_duration or excitation < config.turn_min_excitation:
        reason = (f"too little quasi-steady turning: {duration:.1f} s with std(V gyro_z) "
                  f"{excitation:.2f} m/s^2 (needs >= {config.turn_min_duration:g} s and "
                  f">= {config.turn_min_excitation:g} m/s^2, |d(V gyro_z)/dt| <= "
                  f"{config.turn_max_jerk:g} m/s^3)")
    elif not value > 0.0 or Z95 * std > config.turn_max_relative_ci * value:
        reason = (f"95 % interval +-{100 * Z95 * std / abs(value):.0f} % is wider than "
                  f"+-{100 * config.turn_max_relative_ci:.0f} % (or the slope is not positive): "
                  f"{_missing_turning(value, std, duration, turns if by_turns else 0, config)}")
    return RollGradientFit(value, std, gyro_value, gyro_std, duration, excitation,
                           float(np.max(np.abs(a))), (float(speed.min()), float(speed.max())),
                           reason, turns=turns)


def _missing_turning(value: float, std: float, duration: float, turns: int,
                     config: IdentifyConfig) -> str:
    """Say what driving would narrow a too wide roll-gradient interval (one line).

    ``turns``: the turns whose spread set ``std`` (0 where the residuals set it).
    """
    advice = ("the offset is one per recording, so ground whose bank changes along the turns "
              "scatters the fit; drive steady circles in both directions, on level ground if "
              "there is one")
    if not value > 0.0:
        return advice
    # The half-width shrinks at best as 1/sqrt(duration) for more of the same turning, or, where
    # the spread between turns (the ground) sets it, as Student's quantile over sqrt(turns).
    fitted = f"fitted {math.degrees(value):.2f} deg/(m/s^2)"
    if turns < 3:
        more = duration * ((Z95 * std / (config.turn_max_relative_ci * value)) ** 2 - 1.0)
        return f"at least {more:.0f} s more quasi-steady turning like this ({fitted}); {advice}"
    spread = std * Z95 / float(student_t.ppf(0.975, turns - 1)) * math.sqrt(turns)
    needed = next((n for n in range(turns + 1, 10 * turns + 1000)
                   if student_t.ppf(0.975, n - 1) * spread / math.sqrt(n)
                   <= config.turn_max_relative_ci * value), None)
    more = f"about {needed - turns}" if needed else "many"
    return (f"{more} more turns like these: each meets the ground's bank once ({fitted}); "
            f"{advice}")


def apply_roll_gradient(result: IdentificationResult, fit: RollGradientFit,
                         config: IdentifyConfig) -> None:
    """Set roll_stiffness (else roll_moment_arm) from the gradient where the 3-DOF fit did not.

    ``k = m_s h_s / (K_phi - m_s g h_s)`` fixes one of the two given the other; ``k`` is the
    frame's: the turns' gradient is the IMU's body's, less a configured cab
    (:meth:`ImuMounting.frame_gradient`).
    """
    result.roll_gradient = fit
    if not fit.identifiable:
        return
    todo = {p.name: i for i, p in enumerate(result.parameters) if not p.identifiable}
    name = next((n for n in ("roll_stiffness", "roll_moment_arm") if n in todo), None)
    if name is None:
        return
    v = result.vehicle
    ks = [config.mounting.frame_gradient(k)
          for k in (fit.value - Z95 * fit.std, fit.value, fit.value + Z95 * fit.std)]
    if name == "roll_stiffness":
        values = [v.sprung_mass * v.roll_moment_arm * (1.0 / k + GRAVITY) if k > 0 else math.inf
                  for k in ks]
    else:
        values = [v.roll_stiffness / (v.sprung_mass * (1.0 / k + GRAVITY)) if k > 0 else 0.0
                  for k in ks]
    lower, value, upper = sorted(values)[0], values[1], sorted(values)[2]
    old = result.parameters[todo[name]]
    result.parameters[todo[name]] = replace(old, value=value, lower=lower, upper=upper,
                                            identifiable=True, reason="")
    result.vehicle = v.with_values(**{name: value})
    result.roll_gradient = replace(fit, applied_to=name)
    other = "roll_moment_arm" if name == "roll_stiffness" else "roll_stiffness"
    if other in todo:
        p = result.parameters[todo[other]]
        result.parameters[todo[other]] = replace(
            p, reason=f"{p.reason}; quasi-steady turns fix only the roll gradient, which set "
                      f"{name}")
