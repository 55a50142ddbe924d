"""Sensor fault classes injected into a recorded run, and recovery measured against the clean run.

The fault classes of issue 15 (a hostile tester's) plus in-range variants that the plausibility
ranges let through, so that the innovation gate and the divergence guard are exercised too.
:func:`inject` corrupts the samples of a run (:func:`roll_predictor.offline.events`) over
``[start, start + duration]``; :func:`recovery` compares the steps of the faulted run with those of
the clean run, step by step (same IMU stamps), both against the truth of the plant:

* a step *deviates* when the clean run has an active estimate and the faulted one has none, or
  its roll angle error exceeds the clean run's by more than :data:`ROLL_TOLERANCE`, its LTR
  error the clean run's by more than :data:`LTR_TOLERANCE`, or its warning level differs
  from every level of the clean run within :data:`LEVEL_TIME_TOLERANCE` of the step (a level
  change that comes that much earlier or later than in the clean run is timing, not a fault's
  effect: the level is re-decided at each prediction, every ``prediction.period``);
* **recovery time**: from the end of the fault to the end of the last deviating step (0 if
  none after the fault; infinite if the run ends deviating);
* **outputs lost**: steps from the start of the fault on without an estimate where the clean
  run has one;
* **false warning steps**: steps with a higher warning level than the clean run.

Restarts (:data:`RESETS`, :func:`restart`) are held to a tighter figure, since nothing is wrong
with the data after them: the roll of the restarted run against the clean run's (not the
truth), within :data:`RESTART_TOLERANCE` from :data:`RESTART_TIME` after the restart on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from ..prediction.warning import warnings_only

#: Tolerances of a recovered output (against the clean run).
ROLL_TOLERANCE = math.radians(0.5)  # rad
LTR_TOLERANCE = 0.05
LEVEL_TIME_TOLERANCE = 0.05  # s, 2.5 prediction periods at the default 20 ms

#: A restarted filter's roll is back within this of the clean run's (rad) ...
RESTART_TOLERANCE = math.radians(0.05)
#: ... at the latest this long [s] after the end of the restart's cause.
RESTART_TIME = 5.0

#: IMU field -> (vector: 0 angular velocity, 1 linear acceleration; component).
IMU_FIELDS = {"gyro_x": (0, 0), "gyro_y": (0, 1), "gyro_z": (0, 2),
              "acc_x": (1, 0), "acc_y": (1, 1), "acc_z": (1, 2)}


@dataclass(frozen=True)
class Fault:
    """One fault class: ``fields`` of ``input`` set to ``value`` for ``duration`` [s].

    ``input`` is ``'imu'`` (fields from :data:`IMU_FIELDS`) or ``'steering'`` (road-wheel
    angle, field ``'angle'``); ``duration = 0`` corrupts the first sample at or after the
    start only; ``alternate`` flips the sign of ``value`` from one corrupted sample to the next.
    """

    name: str
    input: str
    fields: tuple[str, ...]
    value: float
    duration: float
    alternate: bool = False


#: The fault classes of the benchmark and the tests (issue 15's, then in-range ones).
FAULTS: tuple[Fault, ...] = (
    Fault("steering 1e12 rad, one sample", "steering", ("angle",), 1e12, 0.0),
    Fault("steering ±3 rad, 2 s", "steering", ("angle",), 3.0, 2.0, alternate=True),
    Fault("yaw rate 10 rad/s, 1 s", "imu", ("gyro_z",), 10.0, 1.0),
    Fault("acc_y 100 m/s², 1 s", "imu", ("acc_y",), 100.0, 1.0),
    Fault("gyro z 1e12, 0.5 s", "imu", ("gyro_z",), 1e12, 0.5),
    Fault("gyro x 1e12, 0.5 s", "imu", ("gyro_x",), 1e12, 0.5),
    Fault("acc_y 1e12, 0.5 s", "imu", ("acc_y",), 1e12, 0.5),
    Fault("NaN in gyro y, acc x, acc z, 1 s", "imu", ("gyro_y", "acc_x", "acc_z"), math.nan,
          1.0),
    Fault("in range: yaw rate 1.5 rad/s, 1 s", "imu", ("gyro_z",), 1.5, 1.0),
    Fault("in range: roll rate 1.5 rad/s, 1 s", "imu", ("gyro_x",), 1.5, 1.0),
    Fault("in range: acc_y 25 m/s², 1 s", "imu", ("acc_y",), 25.0, 1.0),
    Fault("in range: steering 0.8 rad, 2 s", "steering", ("angle",), 0.8, 2.0),
)


def inject(events: Iterable[tuple[float, str, Any]], fault: Fault, start: float
           ) -> Iterator[tuple[float, str, Any]]:
    """Yield ``events`` with ``fault`` applied from ``start`` [s] on (the others unchanged)."""
    end = start + fault.duration
    sign, done = 1.0, False
    for t, name, value in events:
        if name == fault.input and t >= start and (t <= end if fault.duration else not done):
            value, done = _corrupt(name, value, fault, sign * fault.value), True
            sign = -sign if fault.alternate else sign
        yield t, name, value


Events = list[tuple[float, str, Any]]


@dataclass(frozen=True)
class Reset:
    """One class of filter restart: ``apply(events, start)`` makes it happen at ``start`` [s].

    The restarted run's stamps are ``shift`` [s] behind the clean run's from the restart on
    (a time jump); its cause ends ``duration`` [s] after ``start``.
    """

    name: str
    duration: float
    apply: Any
    shift: float = 0.0


def _without(name: str, duration: float):
    def apply(events: Events, start: float) -> Events:
        return [e for e in events if not (e[1] == name and start <= e[0] < start + duration)]
    return apply


def _shifted(offset: float, duration: float, names: tuple[str, ...]):
    def apply(events: Events, start: float) -> Events:
        end = start + duration
        return [(t + offset if n in names and start <= t < end else t, n, v)
                for t, n, v in events]
    return apply


def _cold(events: Events, start: float) -> Events:
    return [e for e in events if e[0] >= start]


#: Restart classes: the IMU silent for 1 s (a "gap" reset, ``max_gap`` 0.5 s), the speed
#: silent for 1 s (inactive, then a re-entry), 0.3 s of IMU stamps an hour ahead (a gap, then a
#: jump back), every stamp 10 s back from the start on (a looping bag: "time jump backwards"),
#: and a cold start (the node started at ``start``).
RESETS: tuple[Reset, ...] = (
    Reset("IMU gap 1 s", 1.0, _without("imu", 1.0)),
    Reset("speed outage 1 s", 1.0, _without("speed", 1.0)),
    Reset("IMU stamps 1 h ahead, 0.3 s", 0.3, _shifted(3600.0, 0.3, ("imu",))),
    Reset("time jump 10 s back", 0.0, _shifted(-10.0, math.inf, ("imu", "steering", "speed")),
          shift=-10.0),
    Reset("cold start", 0.0, _cold),
)


@dataclass(frozen=True)
class Restart:
    """A restarted run against the clean run (see the module docstring).

    ``recovery_time`` [s]: from the end of the cause to the last step whose roll is more than
    :data:`RESTART_TOLERANCE` from the clean run's, or without an estimate where the clean run
    has one (inf: still at the end); ``residual`` [rad]: the largest roll difference from
    :data:`RESTART_TIME` after the end on; ``yaw_rate_residual`` [rad/s] likewise.
    """

    recovery_time: float
    residual: float
    yaw_rate_residual: float
    watched: float  # s of steps compared after the end of the cause


def restart(clean: Sequence[Any], restarted: Sequence[Any], reset: Reset, start: float
            ) -> Restart:
    """Compare the steps (``t``, ``active``, ``state``) of a restarted run with the clean run's."""
    end = start + reset.duration
    by_t, shift, last = {}, 0.0, -math.inf
    for step in restarted:  # stamps shifted from the jump on
        shift = reset.shift if step.t < last - 1.0 else shift
        last = step.t
        by_t[round(step.t - shift, 6)] = step
    last_bad, roll, yaw, final = end, 0.0, 0.0, end
    for ref in clean:
        if ref.t < end or not ref.active:
            continue
        final = ref.t
        step = by_t.get(round(ref.t, 6))
        ok = step is not None and step.active
        d_roll = abs(step.state[3] - ref.state[3]) if ok else math.inf
        if ref.t - end >= RESTART_TIME:
            roll = max(roll, d_roll)
            yaw = max(yaw, abs(step.state[1] - ref.state[1]) if ok else math.inf)
        if not d_roll <= RESTART_TOLERANCE:
            last_bad = ref.t
    time = math.inf if last_bad >= final > end else last_bad - end
    return Restart(time, roll, yaw, final - end)


def _corrupt(name: str, value: Any, fault: Fault, bad: float) -> Any:
    if name != "imu":
        return bad
    vectors = [np.array(v, dtype=float) for v in value[:2]]
    for f in fault.fields:
        vector, component = IMU_FIELDS[f]
        vectors[vector][component] = bad
    return (*vectors, *value[2:])


@dataclass(frozen=True)
class Recovery:
    """Figures of one faulted run against the clean run (see the module docstring)."""

    recovery_time: float  # s after the fault ends; inf: not recovered by the end of the run
    outputs_lost: int
    false_warning_steps: int
    max_roll_error: float  # rad, the largest excess roll error after the fault ended
    steps: int  # steps compared from the start of the fault on


def recovery(clean: Sequence[Any], faulted: Sequence[Any], start: float, end: float,
             truth: Mapping[str, np.ndarray]) -> Recovery:
    """Compare step results (:class:`roll_predictor.pipeline.StepResult`) matched by stamp.

    ``start`` and ``end`` [s] bound the fault; only steps from ``start`` on count. ``truth``
    has arrays ``t`` [s], ``roll`` [rad] and ``ltr`` of the plant.
    """
    stamps = np.array([ref.t for ref in clean])
    levels = np.array([ref.warning_level for ref in clean])
    true_roll = np.interp(stamps, truth["t"], truth["roll"])
    true_ltr = np.interp(stamps, truth["t"], truth["ltr"])
    by_t = {step.t: step for step in faulted}
    last_bad, lost, false_warnings, worst, n = -math.inf, 0, 0, 0.0, 0
    for ref, roll, ltr in zip(clean, true_roll, true_ltr):
        if ref.t < start:
            continue
        n += 1
        step = by_t.get(ref.t)
        level = int(warnings_only([step.warning_level])[0]) if step is not None else 0
        false_warnings += level > ref.warning_level
        if not ref.active:
            continue
        if step is None or not step.active:
            lost += 1
            last_bad = ref.t
            continue
        roll_error = abs(step.state[3] - roll) - abs(ref.state[3] - roll)
        ltr_error = abs(step.ltr - ltr) - abs(ref.ltr - ltr)
        if ref.t > end:
            worst = max(worst, roll_error)
        if (not roll_error <= ROLL_TOLERANCE or ltr_error > LTR_TOLERANCE
                or not _level_near(level, ref.t, stamps, levels)):
            last_bad = ref.t
    final = clean[-1].t
    if last_bad >= final:
        time = math.inf
    else:
        time = max(0.0, last_bad - end) if math.isfinite(last_bad) else 0.0
    return Recovery(time, lost, false_warnings, worst, n)


def _level_near(level: int, t: float, stamps: np.ndarray, levels: np.ndarray) -> bool:
    """Whether the clean run has warning ``level`` within :data:`LEVEL_TIME_TOLERANCE` of ``t``."""
    lo = np.searchsorted(stamps, t - LEVEL_TIME_TOLERANCE, side="left")
    hi = np.searchsorted(stamps, t + LEVEL_TIME_TOLERANCE, side="right")
    return bool(np.any(levels[lo:hi] == level))
