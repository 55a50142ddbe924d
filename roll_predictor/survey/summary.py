"""One bag's survey result from the steps of its replay (plain numpy: no Dask, no rosbags).

Input is a step table (:data:`STEP_COLUMNS`, one entry per filter step, SI units, radians,
``t`` the IMU stamp [s]) and the pipeline's input health. Each step stands for the time ``dt``
to the next one (the last for the median step); a step longer than ``max_step`` (an IMU gap,
after which the filter re-initialises) counts for no time and no distance.

* Distance [m]: held input speed times ``dt``, summed (also while the filter is inactive).
* Profiles: time [s] in each speed bin (:data:`SPEED_EDGES`, input speed) and in each |a_y|
  bin (:data:`AY_EDGES`, estimated a_y of active steps).
* Warning levels: time [s] at each level 0, 1, 2 and unavailable (3: no estimate, for any
  reason but standstill; ``time_unavailable``); warning events are the maximal runs of the
  known levels >= 1 (``level`` 1, caution or higher) and of level >= 2 (``level`` 2,
  critical), so a caution that escalates is one level-1 and one level-2 event.
* Manoeuvres: maximal runs of estimated |a_y| >= ``manoeuvre_ay``, merged across gaps shorter
  than ``manoeuvre_gap`` and at least ``min_manoeuvre`` long; each has its peak estimated
  |LTR| (the risk it is ranked by), the predicted peak, |a_y| peak, speed, highest level and
  shortest time to rollover. The ``top`` riskiest keep a window of ``window`` s either side of
  their peak for plotting.
* Input health: messages received and dropped per input and reason, filter resets per
  reason, the NIS (mean, 95th percentile) and the mean number of measurement channels it sums.

:data:`ADDITIVE` fields and the histograms add up over bags (:mod:`.aggregate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any, Mapping

import numpy as np

from ..prediction.warning import CAUTION, CRITICAL, LEVEL_NAMES, runs, warnings_only
from ..ranges import check_settings, setting

#: Columns of the step table (see the module docstring); ``steer`` is the road-wheel angle the
#: filter used [rad], ``input_speed`` the held speed input [m/s], ``dof`` the number of
#: measurement channels in ``nis``.
STEP_COLUMNS: tuple[str, ...] = ("t", "active", "input_speed", "steer", "yaw_rate", "roll", "ay",
                                 "ltr", "ltr_peak_predicted", "time_to_rollover",
                                 "warning_level", "nis", "dof")

#: Speed bin edges [m/s] (0, 20, ..., 100 km/h and above).
SPEED_EDGES: tuple[float, ...] = tuple(v / 3.6 for v in (0.0, 20.0, 40.0, 60.0, 80.0, 100.0)) + (
    math.inf,)
#: |a_y| bin edges [m/s²].
AY_EDGES: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, math.inf)

#: Inputs of the pipeline, in table order.
INPUTS: tuple[str, ...] = ("imu", "steering", "speed")

#: Per-bag fields that add up over a fleet.
ADDITIVE: tuple[str, ...] = (
    "bag_duration", "steps", "active_steps", "driving_time", "distance",
    *(f"time_{name}" for name in LEVEL_NAMES), "warnings_caution", "warnings_critical",
    "manoeuvres", *(f"received_{name}" for name in INPUTS),
    *(f"dropped_{name}" for name in INPUTS), "resets", "nis_sum", "nis_steps", "dof_sum")

#: Columns of a warning event and of a manoeuvre (besides ``bag``).
EVENT_COLUMNS: tuple[str, ...] = ("start", "t_start", "duration", "level", "speed", "steer",
                                  "ltr_peak", "ltr_peak_predicted", "time_to_rollover")
MANOEUVRE_COLUMNS: tuple[str, ...] = ("index", "start", "t_start", "duration", "peak",
                                      "t_peak", "ltr_peak", "ltr_peak_predicted", "ay_peak",
                                      "speed", "max_level", "min_time_to_rollover")

#: Columns kept in an event window (replay CSV names where they exist, for the plot).
WINDOW_COLUMNS: tuple[str, ...] = ("t", "steer", "yaw_rate", "roll", "ay", "ltr",
                                   "ltr_peak_predicted", "warning_level", "input_speed")


@dataclass(frozen=True)
class SurveyConfig:
    """How a bag is summarised (``survey.*``, not node parameters; SI units)."""

    PREFIX = "survey"

    manoeuvre_ay: float = setting("a manoeuvre is where the estimated |a_y| is at least this",
                                  "m/s^2", 0.05, 20.0, ros=False, default=1.0)
    manoeuvre_gap: float = setting("manoeuvres closer than this merge into one", "s", 0.0, 60.0,
                                   ros=False, default=2.0)
    min_manoeuvre: float = setting("shorter manoeuvres are left out", "s", 0.0, 60.0, ros=False,
                                   default=1.0)
    max_step: float = setting("a step longer than this (an IMU gap) counts for no time or "
                              "distance", "s", 1e-3, 10.0, ros=False, default=0.5)
    window: float = setting("plotted time either side of an event's peak", "s", 1.0, 120.0,
                            ros=False, default=10.0)
    top: int = setting("riskiest manoeuvres kept with a window per bag and shown for the fleet",
                       "", 0, 1000, ros=False, default=10)
    ltr_limit: float = setting("the |LTR| drawn as the limit in the plots", "", 0.1, 2.0,
                               ros=False, default=0.9)

    def __post_init__(self) -> None:
        """Validate ranges; ``ValueError`` names ``survey.<field>`` and its range."""
        check_settings(self)


def step_durations(t: np.ndarray, max_step: float) -> np.ndarray:
    """Time [s] each step stands for: to the next step, the median for the last, 0 over gaps."""
    if t.size == 0:
        return np.zeros(0)
    dt = np.diff(t)
    last = float(np.median(dt)) if dt.size else 0.0
    dt = np.append(dt, last)
    dt[(dt > max_step) | ~np.isfinite(dt) | (dt < 0.0)] = 0.0
    return dt


def time_histogram(values: np.ndarray, dt: np.ndarray, edges: tuple[float, ...]) -> list[float]:
    """Time [s] spent with ``values`` in each bin of ``edges`` (NaN values left out)."""
    ok = np.isfinite(values)
    counts, _ = np.histogram(values[ok], bins=np.asarray(edges), weights=dt[ok])
    return [float(c) for c in counts]


def _nanmax_abs(values: np.ndarray) -> float:
    finite = np.abs(values[np.isfinite(values)])
    return float(finite.max()) if finite.size else math.nan


def _nanmin(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.min()) if finite.size else math.nan


def warning_events(table: Mapping[str, np.ndarray], dt: np.ndarray, t0: float
                   ) -> list[dict[str, float]]:
    """Warning events of both levels, in start order (see the module docstring)."""
    t, level = table["t"], warnings_only(table["warning_level"])
    out = []
    for min_level in (CAUTION, CRITICAL):
        for i, j in runs(level >= min_level):
            span = slice(i, j + 1)
            out.append({"start": float(t[i] - t0), "t_start": float(t[i]),
                        "duration": float(t[j] - t[i] + dt[j]), "level": min_level,
                        "speed": float(table["input_speed"][i]),
                        "steer": float(table["steer"][i]),
                        "ltr_peak": _nanmax_abs(table["ltr"][span]),
                        "ltr_peak_predicted": _nanmax_abs(table["ltr_peak_predicted"][span]),
                        "time_to_rollover": float(table["time_to_rollover"][i])})
    out.sort(key=lambda e: (e["t_start"], e["level"]))
    return out


def manoeuvre_spans(t: np.ndarray, ay: np.ndarray, config: SurveyConfig
                    ) -> list[tuple[int, int]]:
    """Index ranges ``[start, end]`` of the manoeuvres (see the module docstring)."""
    spans: list[tuple[int, int]] = []
    with np.errstate(invalid="ignore"):
        turning = np.abs(ay) >= config.manoeuvre_ay
    for i, j in runs(turning):
        if spans and t[i] - t[spans[-1][1]] < config.manoeuvre_gap:
            spans[-1] = (spans[-1][0], j)
        else:
            spans.append((i, j))
    return [(i, j) for i, j in spans if t[j] - t[i] >= config.min_manoeuvre]


def manoeuvres(table: Mapping[str, np.ndarray], dt: np.ndarray, t0: float,
               config: SurveyConfig) -> list[dict[str, float]]:
    """One record per manoeuvre, in time order (see the module docstring)."""
    t, ltr = table["t"], table["ltr"]
    out = []
    for k, (i, j) in enumerate(manoeuvre_spans(t, table["ay"], config)):
        span = slice(i, j + 1)
        peak = i + int(np.nanargmax(np.abs(ltr[span]))) if np.any(np.isfinite(ltr[span])) else i
        out.append({"index": k, "start": float(t[i] - t0), "t_start": float(t[i]),
                    "duration": float(t[j] - t[i] + dt[j]), "peak": float(t[peak] - t0),
                    "t_peak": float(t[peak]),
                    "ltr_peak": _nanmax_abs(ltr[span]),
                    "ltr_peak_predicted": _nanmax_abs(table["ltr_peak_predicted"][span]),
                    "ay_peak": _nanmax_abs(table["ay"][span]),
                    "speed": float(table["input_speed"][peak]),
                    "max_level": int(np.max(warnings_only(table["warning_level"][span]))),
                    "min_time_to_rollover": _nanmin(table["time_to_rollover"][span])})
    return out


def window(table: Mapping[str, np.ndarray], centre: float, half: float
           ) -> dict[str, np.ndarray]:
    """Return the :data:`WINDOW_COLUMNS` of the steps within ``half`` [s] of ``centre``."""
    t = table["t"]
    keep = slice(int(np.searchsorted(t, centre - half)),
                 int(np.searchsorted(t, centre + half, side="right")))
    return {name: np.asarray(table[name][keep], dtype=np.float32 if name != "t" else float)
            for name in WINDOW_COLUMNS}


def health_fields(health: Mapping[str, Any]) -> dict[str, Any]:
    """Flatten the input health into counts per input, and the reasons.

    ``health`` is ``{"received": {input: n}, "dropped": {input: {reason: n}}, "resets":
    {reason: n}}`` (the pipeline's ``health`` and ``resets``).
    """
    out: dict[str, Any] = {}
    for name in INPUTS:
        out[f"received_{name}"] = int(health["received"].get(name, 0))
        out[f"dropped_{name}"] = int(sum(health["dropped"].get(name, {}).values()))
    out["resets"] = int(sum(health["resets"].values()))
    out["dropped_reasons"] = {name: dict(reasons) for name, reasons in health["dropped"].items()
                              if reasons}
    out["reset_reasons"] = dict(health["resets"])
    return out


def summarize(table: Mapping[str, np.ndarray], health: Mapping[str, Any],
              bag_duration: float, config: SurveyConfig = SurveyConfig()) -> dict[str, Any]:
    """Survey result of one bag: scalars (see :data:`ADDITIVE`), profiles, events, windows.

    ``table`` holds :data:`STEP_COLUMNS` (at least one step), ``health`` the input health
    (:func:`health_fields`), ``bag_duration`` [s] the bag's time span.
    """
    t = np.asarray(table["t"], dtype=float)
    if t.size == 0:
        raise ValueError("no filter step (no IMU message was used)")
    dt = step_durations(t, config.max_step)
    active = np.asarray(table["active"]) == 1.0
    level = np.asarray(table["warning_level"]).astype(int)
    speed = np.asarray(table["input_speed"], dtype=float)
    ay = np.where(active, table["ay"], np.nan)
    nis = np.asarray(table["nis"], dtype=float)
    nis_ok = np.isfinite(nis)
    driving_time = float(dt.sum())
    distance = float(np.sum(np.where(np.isfinite(speed), speed, 0.0) * dt))
    events = warning_events(table, dt, float(t[0]))
    man = manoeuvres(table, dt, float(t[0]), config)
    ltr_abs = np.abs(np.where(active, table["ltr"], np.nan))
    out: dict[str, Any] = {
        "bag_duration": float(bag_duration), "steps": int(t.size),
        "bag_start": datetime.fromtimestamp(float(t[0]), timezone.utc).isoformat(
            timespec="milliseconds"),
        "active_steps": int(active.sum()), "active_fraction": float(active.mean()),
        "driving_time": driving_time, "distance": distance,
        "mean_speed": distance / driving_time if driving_time > 0 else math.nan,
        "max_speed": _nanmax_abs(speed),
        "ay_p95": float(np.nanpercentile(np.abs(ay), 95)) if np.any(np.isfinite(ay))
        else math.nan,
        "ay_max": _nanmax_abs(ay),
        "ltr_max": _nanmax_abs(ltr_abs),
        "ltr_max_start": (float(t[np.nanargmax(ltr_abs)] - t[0]) if np.any(np.isfinite(ltr_abs))
                          else math.nan),
        "ltr_peak_predicted_max": _nanmax_abs(np.asarray(table["ltr_peak_predicted"])),
        "warnings_caution": sum(e["level"] == CAUTION for e in events),
        "warnings_critical": sum(e["level"] == CRITICAL for e in events),
        "manoeuvres": len(man),
        "nis_sum": float(nis[nis_ok].sum()), "nis_steps": int(nis_ok.sum()),
        "dof_sum": float(np.asarray(table["dof"], dtype=float)[nis_ok].sum()),
        "nis_mean": float(nis[nis_ok].mean()) if nis_ok.any() else math.nan,
        "nis_p95": float(np.percentile(nis[nis_ok], 95)) if nis_ok.any() else math.nan,
        "speed_hist": time_histogram(speed, dt, SPEED_EDGES),
        "ay_hist": time_histogram(np.abs(ay), dt, AY_EDGES),
    }
    for value, name in enumerate(LEVEL_NAMES):
        out[f"time_{name}"] = float(dt[level == value].sum())
    out.update(health_fields(health))
    out["events"] = events
    out["manoeuvre_list"] = man
    riskiest = sorted((m for m in man if math.isfinite(m["ltr_peak"])),
                      key=lambda m: -m["ltr_peak"])[:config.top]
    out["windows"] = {f"m{m['index']}": window(table, m["t_peak"], config.window)
                      for m in riskiest}
    return out
