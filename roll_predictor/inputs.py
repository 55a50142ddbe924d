"""The input stage: steering, speed and IMU samples to the filter's inputs, and their health.

:class:`Inputs` is the first stage of :class:`roll_predictor.pipeline.RollPipeline`. It owns:

- the held steering and speed (zero-order hold of the latest accepted sample: steering as a
  road-wheel angle ``(raw - offset) / ratio`` [rad], speed [m/s] forward, both stamped in message
  time [s]) and the low-passed steering rate [rad/s];
- the acceptance of every input by its stamp and value: non-finite values, values outside the
  physical plausibility ranges (:mod:`roll_predictor.estimation.plausibility`), duplicate and
  out-of-order stamps are dropped and counted per input in :class:`InputHealth` (an IMU channel
  alone when only it is bad); a speed below ``-filter.standstill_speed`` is dropped as
  ``backward`` (the model is forward only); a stamp more than ``backward_jump`` before the
  previous one starts that input afresh (for the IMU: the pipeline resets, as for a forward gap
  beyond ``max_gap``, see :meth:`Inputs.imu_step`);
- the IMU's observed period and the samples missing from its stamps (gaps against the period);
- why a held input is stale (:meth:`Inputs.stale_reason`, older than ``input_timeout``);
- the input delay line (:mod:`roll_predictor.estimation.input_delay`): steering and speed stamped
  late (``steering.delay``, ``speed.delay``) are put back in the order of the moments they
  describe, and the IMU samples are handed on in that order;
- the IMU channels in the vehicle frame: IMU vectors (rad/s, m/s²) are given in the IMU frame
  and rotated into the vehicle frame (x forward, y left, z up; REP-103) with the configured
  mounting rotation (roll, pitch, yaw of the IMU in the vehicle frame, :func:`rotation_matrix`);
- the averaging of the IMU samples between filter steps: with ``filter_rate`` > 0 each channel
  is averaged over the interval (boxcar mean, an anti-aliasing filter) and the filter steps at
  that rate, on the stamp of the last sample of the interval; with ``filter_rate`` 0 an IMU
  faster than :data:`AUTO_RATE` (by a third) is averaged to it.

It does not know the filter: the pipeline gives it the standstill speed and is told when a
steering sample is rejected (a steering outage may start).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

from .estimation.input_delay import DelayLine
from .estimation.plausibility import PlausibilityConfig
from .ranges import check_settings, setting

INPUTS: tuple[str, ...] = ("imu", "steering", "speed")


def rotation_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation from the IMU frame to the vehicle frame, ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


#: Observed IMU period: EMA weight of one step, and the step [x period] beyond which a gap
#: counts missing samples.
_PERIOD_WEIGHT, _GAP = 0.02, 1.5
#: This many gaps in a row, all of one length, are a lower sample rate, not lost samples.
_RATE_CHANGE = 5
#: With ``filter.rate`` 0, an IMU faster than this many samples per second (by a third) is
#: averaged down to it: one filter step per sample of a 1 kHz IMU takes a whole core in
#: Python and falls behind (samples lost in the executor's queue) on a loaded machine.
AUTO_RATE = 200.0
#: EMA weight of the stamp jitter, and the jitter (share of the period) above which gaps are
#: not counted.
_JITTER_WEIGHT, _MAX_JITTER = 0.1, 0.1


@dataclass(frozen=True)
class InputConfig:
    """How raw inputs are turned into model inputs, and the time rules (seconds)."""

    steering_ratio: float = setting(
        "raw steering units per road-wheel radian (1 for a road-wheel angle, e.g. 20 for a "
        "steering-wheel angle in rad)", "", 0.05, 100.0, name="steering.ratio", default=1.0)
    steering_offset: float = setting(
        "raw steering value when the wheels point straight ahead", "", -10.0, 10.0,
        name="steering.offset", default=0.0)
    imu_rotation: tuple[float, float, float] = setting(
        "(roll, pitch, yaw) of the IMU frame in the vehicle frame", "rad", -math.pi, math.pi,
        name="imu.rotation", default=(0.0, 0.0, 0.0))
    input_timeout: float = setting(
        "steering or speed older than this (message time) is stale", "s", 0.001, 60.0, default=0.5)
    max_gap: float = setting(
        "an IMU gap longer than this re-initialises the filter", "s", 0.001, 60.0, default=0.5)
    backward_jump: float = setting(
        "a stamp this much before the previous one of the same input is a time jump (filter "
        "and warning logic reset, also on the node clock), a smaller step back is an "
        "out-of-order sample (dropped)", "s", 0.0, 3600.0, default=1.0)
    steer_rate_time_constant: float = setting(
        "low-pass time constant of the steering-rate estimate", "s", 0.0, 10.0, ros=False,
        default=0.1)
    filter_rate: float = setting(
        "filter steps per second; the IMU samples between two steps are averaged (0: one "
        "filter step per IMU sample)", "Hz", 0.0, 1000.0, name="filter.rate", default=0.0)
    steering_delay: float = setting(
        "the steering sample stamped t describes the moment t - delay (CAN latency against the "
        "IMU's stamps); the filter then runs max(steering.delay, speed.delay) behind the newest "
        "IMU sample, inputs aligned (docs/estimation.md)", "s", 0.0, 1.0,
        name="steering.delay", default=0.0)
    speed_delay: float = setting(
        "the speed sample stamped t describes the moment t - delay (see steering.delay)", "s",
        0.0, 1.0, name="speed.delay", default=0.0)
    pitch_compensation: bool = setting(
        "remove from the roll gyro the yaw rate a pitched IMU (road grade, mount tilt) mixes "
        "into it, the pitch from the longitudinal specific force minus dV/dt (docs/estimation.md)",
        name="imu.pitch_compensation", default=True)
    plausibility: PlausibilityConfig = PlausibilityConfig()

    def __post_init__(self) -> None:
        """Validate ranges; ``ValueError`` names the parameter."""
        check_settings(self)


@dataclass
class _Held:
    """Latest sample of a held input."""

    t: float = math.nan
    value: float = math.nan


@dataclass
class InputHealth:
    """Per-input counters for diagnostics.

    ``last_drop`` says why the latest dropped sample was dropped (with its value), stamped
    ``last_drop_stamp`` [s]. For the IMU also: ``period`` [s], the observed sample period,
    ``missing``, samples missing from the stamps (gaps of more than 1.5 periods, up to
    ``max_gap``: a longer one is an outage, a "gap" reset), and
    ``ahead`` [s], how far the newest stamp was ahead of the receive time (negative: behind)
    and ``arrival`` [s], that receive time (when given: NaN otherwise).
    """

    received: int = 0
    last_stamp: float = math.nan
    dropped: Counter = field(default_factory=Counter)
    last_drop: str = ""
    last_drop_stamp: float = math.nan
    period: float = math.nan
    missing: int = 0
    ahead: float = math.nan
    arrival: float = math.nan
    # gaps in a row, the samples they miss (not yet counted), how many of the latest in a row
    # had one length, the latest gap [s]
    _gaps: tuple[int, int, int, float] = (0, 0, 0, math.nan)
    _jitter: float = _MAX_JITTER  # mean |step - period| / period of the regular steps (at the
    # limit until regular steps have shown it)
    # early steps (shorter than the period by _GAP) in a row of one length, the latest [s]
    _early: tuple[int, float] = (0, math.nan)

    def drop(self, key: str, t: float, detail: str = "") -> None:
        """Count a dropped sample under ``key``; ``detail`` (else ``key``) is shown."""
        self.dropped[key] += 1
        self.last_drop, self.last_drop_stamp = detail or key, t

    def observe_step(self, dt: float, max_gap: float = math.inf) -> None:
        """Account for a step ``dt`` [s] > 0 between two samples: period and missing samples.

        Gaps count as missing samples once a regular step follows; :data:`_RATE_CHANGE` gaps
        in a row of one length (within the jitter allowance) are a lower rate instead (the
        period is re-seeded, nothing counted): gaps of a stream that loses samples at random
        (an executor that falls behind) vary in length and are counted, and a step shorter than
        the period by as much re-seeds it again (a faster rate). Stamps
        whose regular steps jitter by more than :data:`_MAX_JITTER` of the period (stamped on
        receipt, not by the sensor) cannot tell a gap from jitter: nothing is counted then,
        nor before regular steps have shown the jitter to be lower, nor for a gap that is not
        a whole number of periods within the jitter (a late sample, not a lost one). A step shorter
        than the period by the gap ratio re-seeds the period (a faster rate) where the regular
        steps have shown the stamps' jitter below :data:`_MAX_JITTER`, or once
        :data:`_RATE_CHANGE` of them in a row have one length; otherwise it is an early sample
        of jittery stamps: re-seeding on it would make every regular step after it read as a
        gap of many samples.
        A step longer than ``max_gap`` [s] is an outage of the stream (the filter
        re-initialises, a "gap" reset), not samples lost from it: it counts none.
        """
        period = self.period
        if not math.isfinite(period):  # first step
            self.period, self._gaps = dt, (0, 0, 0, math.nan)
        elif _GAP * dt < period:
            self._early_step(dt)
        elif dt <= _GAP * period:
            self.period = period + _PERIOD_WEIGHT * (dt - period)
            self._early = (0, math.nan)
            self._jitter += _JITTER_WEIGHT * (abs(dt - period) / period - self._jitter)
            if self._jitter <= _MAX_JITTER:
                self.missing += self._gaps[1]
            self._gaps = (0, 0, 0, math.nan)
        else:
            count, lost, steady, previous = self._gaps
            steady = steady + 1 if abs(dt - previous) <= _MAX_JITTER * previous else 1
            if steady >= _RATE_CHANGE:
                self.period, self._gaps = dt, (0, 0, 0, math.nan)
                return
            periods = dt / period
            whole = abs(periods - round(periods)) <= _MAX_JITTER + 2.0 * self._jitter
            lost += round(periods) - 1 if dt <= max_gap and whole else 0
            self._gaps = (count + 1, lost, steady, dt)

    def _early_step(self, dt: float) -> None:
        """Take a step shorter than the period by the gap ratio: jitter, or a faster rate."""
        early, previous = self._early
        early = early + 1 if abs(dt - previous) <= _MAX_JITTER * previous else 1
        if self._jitter < _MAX_JITTER or early >= _RATE_CHANGE:
            # regular stamps, or a run of one length: a faster rate; its jitter not yet shown
            self.period, self._gaps, self._early = dt, (0, 0, 0, math.nan), (0, math.nan)
            self._jitter = _MAX_JITTER
            return
        self._early = (early, dt)
        self._jitter += _JITTER_WEIGHT * (abs(dt - self.period) / self.period - self._jitter)


@dataclass
class _Average:
    """IMU channels accumulated since the last filter step (``filter_rate`` > 0)."""

    sums: dict = field(default_factory=dict)
    counts: Counter = field(default_factory=Counter)
    variances: dict = field(default_factory=dict)

    def add(self, z: Mapping[str, float], std: Mapping[str, float] | None) -> None:
        for name, value in z.items():
            self.sums[name] = self.sums.get(name, 0.0) + value
            self.counts[name] += 1
        for name, s in (std or {}).items():
            self.variances[name] = self.variances.get(name, 0.0) + s * s

    def mean(self, default_std) -> tuple[dict[str, float], dict[str, float]]:
        """Channel means and their standard deviations (white sample noise: std / sqrt(n))."""
        z = {name: total / self.counts[name] for name, total in self.sums.items()}
        std = {}
        for name, n in self.counts.items():
            var = self.variances.get(name)
            var = default_std(name) ** 2 * n if var is None else var
            std[name] = math.sqrt(var) / n
        return z, std


def _delay_line(inputs: InputConfig) -> DelayLine | None:
    """Return the delay line of ``inputs``' steering and speed delays (None when both are 0)."""
    delays = {"steering": inputs.steering_delay, "speed": inputs.speed_delay}
    return DelayLine(delays) if any(delays.values()) else None


class Inputs:
    """The input stage of the pipeline: held inputs, IMU stamps and channels, health, delays.

    ``standstill_speed`` returns the current ``filter.standstill_speed`` [m/s] (a speed below
    its negative is dropped as backward); ``on_steering_rejected`` is called when a steering
    sample is implausible (the held steering goes stale: the pipeline may open an outage).
    """

    def __init__(self, config: InputConfig, standstill_speed: Callable[[], float],
                 on_steering_rejected: Callable[[], None]) -> None:
        self.config = config
        self._set_rotation(config)
        self._standstill_speed = standstill_speed
        self._on_steering_rejected = on_steering_rejected
        #: Latest accepted steering (road-wheel angle [rad]) and speed [m/s].
        self.steer = _Held()
        self.speed = _Held()
        self.steer_rate = 0.0  # low-passed steering rate [rad/s]
        self._last_imu = math.nan
        self._last_step = math.nan  # time of the last filter step
        self._average = _Average()
        #: Input delays (:mod:`roll_predictor.estimation.input_delay`); None without delays.
        self.delay_line = _delay_line(config)
        self.health = {name: InputHealth() for name in INPUTS}

    def reconfigure(self, config: InputConfig) -> None:
        """Continue with ``config``; a changed delay drops what the delay line held."""
        if (config.steering_delay, config.speed_delay) != (self.config.steering_delay,
                                                           self.config.speed_delay):
            self.delay_line = _delay_line(config)  # what the old one held is dropped
        self.config = config
        self._set_rotation(config)

    def _set_rotation(self, config: InputConfig) -> None:
        """Take ``config``'s IMU rotation and the per-channel lookups of the IMU step."""
        #: Rotation from the IMU frame to the vehicle frame of the current ``config``.
        self.rotation = rotation_matrix(*config.imu_rotation)
        # An axis-aligned rotation (entries 0 and +-1: the products are exact, so any order of
        # the sums gives numpy's result) is applied in plain floats, a few times faster.
        aligned = bool(np.isin(self.rotation, (-1.0, 0.0, 1.0)).all())
        self._rows = tuple(map(tuple, self.rotation.tolist())) if aligned else None
        limits = config.plausibility
        self._limits = (limits.max_yaw_rate, limits.max_roll_rate, limits.max_specific_force)

    def restart(self, now: float | None = None) -> None:
        """Start the IMU time line afresh (a filter reset): no step, average or delayed input.

        ``now`` [s], after a jump back in time: held steering or speed stamped later than it
        are dropped, else they would look fresh until their stamps are reached again.
        """
        self._last_imu = self._last_step = math.nan
        self._average = _Average()
        if self.delay_line is not None:
            self.delay_line.clear()
        if now is not None:
            if self.steer.t > now:
                self.steer, self.steer_rate = _Held(), 0.0
            if self.speed.t > now:
                self.speed = _Held()

    # ----------------------------------------------------------------------- held inputs
    def _accept_held(self, name: str, held: _Held, t: float, value: float) -> bool:
        health = self.health[name]
        if self.delay_line is None:  # else counted on arrival
            health.received += 1
        if not (math.isfinite(t) and math.isfinite(value)):
            health.drop("non-finite", t)
            return False
        if math.isfinite(held.t) and t <= held.t:
            if t < held.t - self.config.backward_jump:
                held.t = math.nan  # time jump: start this input afresh
            else:
                health.drop("duplicate" if t == held.t else "out-of-order", t)
                return False
        return True

    def on_steering(self, t: float, raw: float) -> bool:
        """Steering sample at message time ``t`` [s], raw units; returns whether it was used.

        With input delays the sample is held until the filter reaches the moment it describes
        (``t - steering.delay``) and True is returned; a drop is then counted in
        :attr:`health` when it is taken.
        """
        if self.delay_line is not None:
            return self._hold("steering", t, raw)
        return self._take_steering(t, raw)

    def _take_steering(self, t: float, raw: float) -> bool:
        if not self._accept_held("steering", self.steer, t, raw):
            return False
        delta = (raw - self.config.steering_offset) / self.config.steering_ratio
        implausible = self.config.plausibility.steering(delta, self.steer.value,
                                                        t - self.steer.t)
        if implausible:
            self.health["steering"].drop("out-of-range", t, implausible)
            self._on_steering_rejected()
            return False
        self.health["steering"].last_stamp = t
        if math.isfinite(self.steer.t):
            dt = t - self.steer.t
            rate = (delta - self.steer.value) / dt
            alpha = dt / (dt + self.config.steer_rate_time_constant)
            self.steer_rate += alpha * (rate - self.steer_rate)
        self.steer = _Held(t, delta)
        return True

    def on_speed(self, t: float, speed: float) -> bool:
        """Forward speed sample [m/s] at message time ``t`` [s]; returns whether it was used.

        With input delays: as :meth:`on_steering` (the moment ``t - speed.delay``).
        """
        if self.delay_line is not None:
            return self._hold("speed", t, speed)
        return self._take_speed(t, speed)

    def _hold(self, name: str, t: float, value: float) -> bool:
        """Put a held input's sample into the delay line (a non-finite stamp is dropped)."""
        self.health[name].received += 1
        if not math.isfinite(t):
            self.health[name].drop("non-finite", t)
            return False
        self.delay_line.push(name, t, value)
        return True

    def _take_speed(self, t: float, speed: float) -> bool:
        if not self._accept_held("speed", self.speed, t, speed):
            return False
        implausible = self.config.plausibility.speed(speed)
        if implausible:
            self.health["speed"].drop("out-of-range", t, implausible)
            return False
        if speed < -self._standstill_speed():  # the model is forward only
            self.health["speed"].drop("backward", t, f"backward speed {speed:.3g} m/s "
                                      "(reversing, or the sign of the speed input is wrong)")
            return False
        self.health["speed"].last_stamp = t
        self.speed = _Held(t, speed)
        return True

    def age(self, name: str, now: float) -> float:
        """Age [s] of the latest steering or speed sample at time ``now`` (inf if none)."""
        held = self.steer if name == "steering" else self.speed
        return now - held.t if math.isfinite(held.t) else math.inf

    def stale_reason(self, name: str, t: float) -> str:
        """Why held input ``name`` is stale at IMU time ``t`` [s], the real cause first."""
        ahead = self.health["imu"].ahead
        age = self.age(name, t)
        if ahead > self.config.input_timeout:
            return (f"IMU stamps {ahead:.3g} s ahead of the clock ({name} {age:.3g} s older "
                    f"than the IMU)")
        health = self.health[name]
        if health.last_drop_stamp > t - age:  # dropped since the newest sample used
            return f"{name} rejected ({health.last_drop})"
        return f"{name} missing or stale"

    # ----------------------------------------------------------------------- IMU samples
    def arrive_imu(self, t: float, sample: tuple) -> tuple[float, tuple] | None:
        """Count an IMU sample stamped ``t`` [s]; the (stamp, sample) to take now, if any.

        Without input delays that is this one. With them, the oldest IMU sample the delay line
        completes (``max(steering.delay, speed.delay)`` before ``t``), the steering and speed
        released before it taken first; None while none is complete.
        """
        self.health["imu"].received += 1  # on arrival (with delays: taken later, in order)
        line = self.delay_line
        if line is None or not math.isfinite(t):
            return t, sample
        if t < line.newest_imu - self.config.backward_jump:
            line.clear()  # a time jump: what is held belongs to the old time line
        line.push("imu", t, sample)
        for name, moment, value in line.release():
            if name == "steering":
                self._take_steering(moment, value)
            elif name == "speed":
                self._take_speed(moment, value)
            else:
                return moment, value
        return None

    def imu_step(self, t: float) -> tuple[float, str] | None:
        """Step [s] since the previous IMU sample and the reset it calls for ("": none).

        None when the sample is dropped (non-finite, duplicate or out-of-order stamp, counted).
        A stamp more than ``backward_jump`` back calls for "time jump backwards" (the step is
        negative), a step beyond ``max_gap`` for "gap"; the first step is NaN.
        """
        health = self.health["imu"]
        if not math.isfinite(t):
            health.drop("non-finite stamp", t)
            return None
        dt = t - self._last_imu if math.isfinite(self._last_imu) else math.nan
        if dt <= 0.0:
            if dt < -self.config.backward_jump:
                return dt, "time jump backwards"
            health.drop("duplicate" if dt == 0.0 else "out-of-order", t)
            return None
        if dt > 0.0:
            health.observe_step(dt, self.config.max_gap)
            if dt > self.config.max_gap:
                return dt, "gap"
        return dt, ""

    def take_imu_stamp(self, t: float, received: float) -> None:
        """Accept the IMU stamp ``t`` [s] received at ``received`` [s] (NaN: unknown)."""
        health = self.health["imu"]
        health.last_stamp = t
        health.ahead, health.arrival = t - received, received
        self._last_imu = t

    def filter_step(self, t: float, z: dict[str, float], std: Mapping[str, float] | None,
                    default_std: Callable[[str], float]
                    ) -> tuple[float, dict[str, float], Mapping[str, float] | None] | None:
        """Return the filter step at ``t`` [s]: length [s], channels, std (None: averaged).

        At :attr:`step_rate` > 0 the channels are accumulated until the step is due (within
        half a sample period), then their means are the step's (``default_std``: a channel's
        std when ``std`` does not give it). The first step's length is NaN.
        """
        health = self.health["imu"]
        step_dt = t - self._last_step if math.isfinite(self._last_step) else math.nan
        rate = self.step_rate
        if rate > 0.0 and math.isfinite(step_dt):
            self._average.add(z, std)
            half_sample = 0.5 * health.period if math.isfinite(health.period) else 0.0
            if step_dt < 1.0 / rate - half_sample:
                return None
            z, std = self._average.mean(default_std)
            self._average = _Average()
        self._last_step = t
        return step_dt, z, std

    @property
    def step_rate(self) -> float:
        """Filter steps per second (0: one per IMU sample): ``filter.rate``, else automatic.

        With ``filter.rate`` 0 an IMU observed faster than ``4/3`` :data:`AUTO_RATE` is
        averaged to :data:`AUTO_RATE` (the node's diagnostics say so).
        """
        if self.config.filter_rate > 0.0:
            return self.config.filter_rate
        period = self.health["imu"].period
        return AUTO_RATE if period * AUTO_RATE < 0.75 else 0.0

    def channels(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray
                 ) -> dict[str, float]:
        """Return the filter's channels in the vehicle frame, without non-finite or implausible.

        A non-finite IMU component spoils only the channels the rotation mixes it into (a NaN
        in ``angular_velocity.y`` leaves yaw and roll rate of an upright IMU intact).
        """
        yaw, roll, lateral = self._rotated(angular_velocity, linear_acceleration)
        max_yaw, max_roll, max_lateral = self._limits
        if abs(yaw) <= max_yaw and abs(roll) <= max_roll and abs(lateral) <= max_lateral:
            return {"yaw_rate": yaw, "roll_rate": roll, "lateral_accel": lateral}
        return self._checked(t, {"yaw_rate": yaw, "roll_rate": roll, "lateral_accel": lateral},
                             (np.asarray(angular_velocity, dtype=float),
                              np.asarray(linear_acceleration, dtype=float)))

    def _rotated(self, angular_velocity: np.ndarray, linear_acceleration: np.ndarray
                 ) -> tuple[float, float, float]:
        """Yaw rate, roll rate [rad/s] and lateral specific force [m/s²] in the vehicle frame."""
        rows = self._rows
        if rows is None:
            omega = self.rotation @ np.asarray(angular_velocity, dtype=float)
            acc = self.rotation @ np.asarray(linear_acceleration, dtype=float)
            return float(omega[2]), float(omega[0]), float(acc[1])
        (r0, r1, r2), (a0, a1, a2), (y0, y1, y2) = rows
        wx, wy, wz = angular_velocity
        ax, ay, az = linear_acceleration
        return (float(y0 * wx + y1 * wy + y2 * wz), float(r0 * wx + r1 * wy + r2 * wz),
                float(a0 * ax + a1 * ay + a2 * az))

    def forward_specific_force(self, linear_acceleration: np.ndarray) -> float:
        """Longitudinal specific force [m/s²] in the vehicle frame of an IMU-frame vector."""
        rows = self._rows
        if rows is None:
            return float(self.rotation[0] @ np.asarray(linear_acceleration, dtype=float))
        ax, ay, az = linear_acceleration
        f0, f1, f2 = rows[0]
        return float(f0 * ax + f1 * ay + f2 * az)

    def _checked(self, t: float, z: dict[str, float], vectors: tuple[np.ndarray, np.ndarray]
                 ) -> dict[str, float]:
        """``z`` without its non-finite or implausible channels (each drop counted)."""
        health = self.health["imu"]
        for name, value in list(z.items()):
            if not math.isfinite(value):
                value = self._finite_part(name, vectors)
                if value is None:
                    del z[name]
                    health.drop("non-finite channel", t, f"{name} not finite")
                    continue
                z[name] = value
            implausible = self.config.plausibility.channel(name, value)
            if implausible:
                del z[name]
                health.drop(f"out-of-range {name}", t, implausible)
        return z

    def _finite_part(self, name: str, vectors: tuple[np.ndarray, np.ndarray]) -> float | None:
        """Channel ``name`` from the components the rotation uses, None if one is not finite."""
        vector, row = {"yaw_rate": (0, 2), "roll_rate": (0, 0), "lateral_accel": (1, 1)}[name]
        weights, v = self.rotation[row], vectors[vector]
        used = weights != 0.0
        if not np.isfinite(v[used]).all():
            return None
        return float(weights[used] @ v[used])
