"""Time-aligned sensor samples to estimates, predictions and warnings (the node's core).

:class:`RollPipeline` is what the ROS node, the bag replay and the offline evaluation all run:
it takes timestamped steering, speed and IMU samples (message time, seconds), keeps the latest
steering and speed (zero-order hold), and on each IMU sample predicts the filter over the step
since the previous IMU sample, updates it, propagates the prediction horizon and updates the
warning level. Bad input never reaches the filter: non-finite values, values outside the
physical plausibility ranges (:mod:`roll_predictor.plausibility`), duplicate and out-of-order
stamps are dropped and counted per input (an IMU channel alone when only it is bad); a backward
jump larger than ``backward_jump`` (a bag that loops) and a forward gap beyond ``max_gap``
re-initialise the filter (keeping learned sensor biases); steering or speed older than
``input_timeout`` in message time make the estimate inactive instead of propagating on stale
data. Missing IMU samples are counted from the stamps (gaps against the observed period). A
filter that diverges anyway (:mod:`roll_predictor.divergence`) is reset and the reset named.

With ``filter_rate`` > 0 the IMU samples are averaged between filter steps (boxcar mean of each
channel over the interval, an anti-aliasing filter) and the filter steps at that rate, on the
stamp of the last sample of the interval: a 1 kHz IMU then costs one filter step per interval.
With ``filter_rate`` 0 an IMU faster than :data:`AUTO_RATE` (by a third) is averaged to it.
A speed below ``-filter.standstill_speed`` is dropped as ``backward`` (the model is forward
only). A step without an estimate for any reason but standstill publishes the warning level
:data:`roll_predictor.warning.UNAVAILABLE` (:attr:`StepResult.published_level`).
Below ``filter.min_speed`` the filter blends in its kinematic low-speed model; it is inactive
only at standstill, where the gyro samples update the gyro biases
(:meth:`RollEstimator.standstill_update`).

IMU vectors are given in the IMU frame and rotated into the vehicle frame (x forward, y left,
z up) with the configured mounting rotation (roll, pitch, yaw of the IMU in the vehicle frame);
the yaw rate a pitched IMU (road grade, mount tilt) mixes into the roll gyro is taken out
(:mod:`roll_predictor.imu_pitch`). The steering input is converted to a road-wheel angle as
``(raw - offset) / ratio`` and enters the filters as ``tan`` of it (the kinematic single
track). Steering and speed stamped late (``steering.delay``, ``speed.delay``) are put back in
the order of the moments they describe by :mod:`roll_predictor.input_delay`.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .estimation.divergence import BIAS_PERSISTENCE, BIAS_RESET_WINDOW, Divergence, DivergenceGuard
from .estimation.estimate import Estimate, Step
from .estimation.estimator import MODEL_MODES, EstimatorConfig, RollEstimator, model_blend
from .estimation.imu_pitch import ImuPitch, corrected_roll_rate
from .estimation.input_delay import DelayLine
from .estimation.plausibility import PlausibilityConfig
from .estimation.steering_coast import SteeringCoast
from .learning.adaptation import Adaptation, NoAdaptation, make_adaptation
from .learning.roll_adaptation import Learner
from .learning.settings import LoadEstimationConfig
from .model.vehicle import VehicleParams
from .prediction.anchor import HorizonAnchor
from .prediction.horizon import Prediction, PredictionConfig, Predictor
from .prediction.warning import UNAVAILABLE, WarningConfig, WarningLogic
from .ranges import check_settings, setting

INPUTS: tuple[str, ...] = ("imu", "steering", "speed")
#: Time constant [s] of the low-passed speed that sets the 3-DOF filter's share: the share
#: changes smoothly in time, not with every speed sample's noise.
BLEND_TIME_CONSTANT = 0.5
#: Share of the rear tyres' slip angle by which the estimated side slip is uncertain (the
#: linear tyres' error; it limits how far the IMU pitch follows in a turn, :mod:`.imu_pitch`).
TYRE_SLIP_SHARE = 0.3
#: Inactive reason at standstill (below ``filter.standstill_speed``).
STANDSTILL = "speed below minimum (standstill)"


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


def check_min_speeds(estimator: EstimatorConfig, prediction: PredictionConfig) -> None:
    """Raise ``ValueError`` unless ``prediction.min_speed <= filter.min_speed``.

    The pipeline asks the predictor for the current LTR and the horizon whenever the filter is
    active, i.e. down to ``filter.min_speed``; a predictor that is not valid there would leave
    active estimates without a prediction.
    """
    if prediction.min_speed > estimator.min_speed:
        raise ValueError(
            f"prediction.min_speed = {prediction.min_speed} m/s must not exceed "
            f"filter.min_speed = {estimator.min_speed} m/s (the prediction must be valid "
            f"wherever the estimate is active)")


@dataclass(frozen=True)
class StepResult(Estimate):
    """Everything one filter step produces: its :class:`Estimate` completed by ``finish``.

    ``ltr`` and ``prediction`` are NaN and None while inactive or below
    ``prediction.min_speed``. ``roll_moment_arm`` [m] is the online estimate of h_s with its
    standard deviation ``roll_moment_arm_std`` [m] when load estimation is enabled; when it is
    disabled it is the configured vehicle's h_s and the standard deviation is NaN (not
    estimated). ``load_fraction`` and its ``load_fraction_std`` (0: empty, 1: full load case)
    are NaN when load estimation is disabled.
    """

    ltr: float = math.nan
    prediction: Prediction | None = None
    warning_level: int = 0
    roll_moment_arm: float = math.nan
    roll_moment_arm_std: float = math.nan
    load_fraction: float = math.nan
    load_fraction_std: float = math.nan

    @property
    def published_level(self) -> int:
        """The level the outputs carry: ``warning_level``, or ``UNAVAILABLE`` while blind.

        Blind is inactive for any reason but standstill (a truck at rest is known not to
        roll over: level none); below ``prediction.min_speed`` the estimate is active and the
        level is the warning logic's (none).
        """
        if self.active or self.inactive_reason == STANDSTILL:
            return self.warning_level
        return UNAVAILABLE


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
        a whole number of periods within the jitter (a late sample, not a lost one).
        A step longer than ``max_gap`` [s] is an outage of the stream (the filter
        re-initialises, a "gap" reset), not samples lost from it: it counts none.
        """
        period = self.period
        if not math.isfinite(period) or _GAP * dt < period:  # first step, or a faster rate
            self.period, self._gaps = dt, (0, 0, 0, math.nan)
        elif dt <= _GAP * period:
            self.period = period + _PERIOD_WEIGHT * (dt - period)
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


class RollPipeline:
    """Estimator, predictor and warning logic behind one time-keeping front."""

    def __init__(self, vehicle: VehicleParams, estimator: EstimatorConfig = EstimatorConfig(),
                 prediction: PredictionConfig = PredictionConfig(),
                 warning: WarningConfig = WarningConfig(),
                 inputs: InputConfig = InputConfig(),
                 load_estimation: LoadEstimationConfig = LoadEstimationConfig()) -> None:
        check_min_speeds(estimator, prediction)
        self.vehicle = vehicle
        self.inputs = inputs
        self.estimator = RollEstimator(vehicle, estimator)
        #: The kinematic low-speed filter (runs below ``filter.min_speed``).
        self.kinematic = RollEstimator(vehicle, estimator, kinematic=True)
        #: Share of the 3-DOF filter in the published estimate (nan while inactive).
        self.model_blend = math.nan
        self._blend_speed = math.nan  # low-passed speed [m/s] of the share
        self.predictor = Predictor(vehicle, prediction, noise=estimator.noise)
        self.warning = WarningLogic(warning, inputs.backward_jump)
        self.anchor = HorizonAnchor(self.predictor.axles, prediction.residual_time_constant)
        self._rotation = rotation_matrix(*inputs.imu_rotation)
        self._guard = DivergenceGuard(vehicle, inputs.plausibility, self.estimator.n)
        self._steer = _Held()
        self._speed = _Held()
        self._steer_rate = 0.0
        self._last_imu = math.nan
        self._last_step = math.nan  # time of the last filter step
        self._average = _Average()
        #: Input delays (:mod:`roll_predictor.input_delay`); None without delays.
        self.delay_line = _delay_line(inputs)
        #: Pitch of the IMU above the horizontal (grade and mount tilt, :mod:`.imu_pitch`).
        self.pitch = ImuPitch()
        self._lateral_velocity = (0.0, 0.0)  # v_y and its std [m/s] of the latest estimate
        self.sample_dropped = False  # whether estimate() dropped its sample
        self.last_reset = ""  # why the filter was last reset, with the detail
        # bias state -> (first, last) time of the current episode of divergences implicating it
        self._suspects: dict[int, tuple[float, float]] = {}
        self._coast: SteeringCoast | None = None  # the steering outage the filter rides out
        self._prediction: tuple[float, Prediction] | None = None
        self.health = {name: InputHealth() for name in INPUTS}
        self.resets: Counter = Counter()
        self.inactive_reason = "waiting for inputs"
        #: Load estimation or roll adaptation (:mod:`roll_predictor.adaptation`).
        self.adaptation: Adaptation | NoAdaptation = make_adaptation(
            load_estimation, vehicle, estimator, self._swap_vehicle)

    @property
    def load(self) -> Learner | None:
        """The learner of load estimation or roll adaptation, None when disabled."""
        return self.adaptation.learner

    @property
    def rotation(self) -> np.ndarray:
        """Rotation from the IMU frame to the vehicle frame of the current ``inputs``."""
        return self._rotation

    # ----------------------------------------------------------------------- configuration
    def configure(self, vehicle: VehicleParams | None = None,
                  estimator: EstimatorConfig | None = None,
                  prediction: PredictionConfig | None = None,
                  warning: WarningConfig | None = None,
                  inputs: InputConfig | None = None,
                  load_estimation: LoadEstimationConfig | None = None) -> None:
        """Change configuration at run time, keeping the estimate where the state layout allows.

        ``load_estimation`` may change only the fields the estimator reads at every step (the
        run-time ones of :data:`roll_predictor.params.LOAD_ESTIMATION_READ_ONLY`'s complement);
        it is ignored while load estimation is disabled.
        """
        check_min_speeds(estimator or self.estimator.config, prediction or self.predictor.config)
        if vehicle is not None or estimator is not None:
            self.adaptation.cancel()
            self._coast = None  # the new filter keeps the state; the outage starts anew
            self.vehicle = vehicle or self.vehicle
            config = estimator or self.estimator.config
            self.estimator = _rebuilt(self.estimator, RollEstimator(self.vehicle, config))
            self.kinematic = _rebuilt(self.kinematic, RollEstimator(
                self.vehicle, config, kinematic=True))
        if vehicle is not None or estimator is not None or prediction is not None:
            self.predictor = Predictor(self.vehicle, prediction or self.predictor.config,
                                       noise=self.estimator.config.noise)
            self._prediction = None
            self.anchor = HorizonAnchor(self.predictor.axles,
                                        self.predictor.config.residual_time_constant)
        if inputs is not None:
            if (inputs.steering_delay, inputs.speed_delay) != (self.inputs.steering_delay,
                                                               self.inputs.speed_delay):
                self.delay_line = _delay_line(inputs)  # what the old one held is dropped
            self.inputs = inputs
            self._rotation = rotation_matrix(*inputs.imu_rotation)
            self.warning.backward_jump = inputs.backward_jump
        if warning is not None:
            self.warning = WarningLogic(warning, self.inputs.backward_jump)
        self._guard = DivergenceGuard(self.vehicle, self.inputs.plausibility, self.estimator.n)
        if load_estimation is not None:
            self.adaptation.reconfigure(load_estimation)

    def _swap_vehicle(self, vehicle: VehicleParams) -> RollEstimator:
        """Continue with ``vehicle`` (learned); the new 3-DOF filter."""
        self.configure(vehicle=vehicle)
        return self.estimator

    def reset(self, reason: str, now: float | None = None, detail: str = "") -> None:
        """Re-initialise filter and warning logic (keeping sensor biases); count the reason.

        ``now`` [s], after a jump back in time: held steering or speed stamped later than it
        are dropped, else they would look fresh until their stamps are reached again.
        ``detail`` is added to the reason in :attr:`last_reset` and the inactive reason.
        """
        self._restart(reason, detail)
        self.estimator.reset(keep_biases=True)
        self.kinematic.reset(keep_biases=True)
        self._last_imu = self._last_step = math.nan
        self._average = _Average()
        if self.delay_line is not None:
            self.delay_line.clear()
        self.pitch.reset()
        if now is not None:
            if self._steer.t > now:
                self._steer, self._steer_rate = _Held(), 0.0
            if self._speed.t > now:
                self._speed = _Held()

    def _restart(self, reason: str, detail: str) -> None:
        """Count a reset and restart what follows the filter (warning, prediction, load)."""
        self.resets[reason] += 1
        self.last_reset = f"{reason}: {detail}" if detail else reason
        self.warning.reset()
        self.anchor.reset()
        self._prediction = None
        self._coast = None
        self.inactive_reason = f"reset: {self.last_reset}"
        self.model_blend = self._blend_speed = math.nan
        self.adaptation.restart()

    # ----------------------------------------------------------------------- held inputs
    def _accept_held(self, name: str, held: _Held, t: float, value: float) -> bool:
        health = self.health[name]
        if self.delay_line is None:  # else counted on arrival
            health.received += 1
        if not (math.isfinite(t) and math.isfinite(value)):
            health.drop("non-finite", t)
            return False
        if math.isfinite(held.t) and t <= held.t:
            if t < held.t - self.inputs.backward_jump:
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
        if not self._accept_held("steering", self._steer, t, raw):
            return False
        delta = (raw - self.inputs.steering_offset) / self.inputs.steering_ratio
        implausible = self.inputs.plausibility.steering(delta, self._steer.value,
                                                        t - self._steer.t)
        if implausible:
            self.health["steering"].drop("out-of-range", t, implausible)
            self._open_coast()
            return False
        self.health["steering"].last_stamp = t
        if math.isfinite(self._steer.t):
            dt = t - self._steer.t
            rate = (delta - self._steer.value) / dt
            alpha = dt / (dt + self.inputs.steer_rate_time_constant)
            self._steer_rate += alpha * (rate - self._steer_rate)
        self._steer = _Held(t, delta)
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
        if not self._accept_held("speed", self._speed, t, speed):
            return False
        implausible = self.inputs.plausibility.speed(speed)
        if implausible:
            self.health["speed"].drop("out-of-range", t, implausible)
            return False
        if speed < -self.estimator.config.standstill_speed:  # the model is forward only
            self.health["speed"].drop("backward", t, f"backward speed {speed:.3g} m/s "
                                      "(reversing, or the sign of the speed input is wrong)")
            return False
        self.health["speed"].last_stamp = t
        self._speed = _Held(t, speed)
        return True

    def input_age(self, name: str, now: float) -> float:
        """Age [s] of the latest steering or speed sample at time ``now`` (inf if none)."""
        held = self._steer if name == "steering" else self._speed
        return now - held.t if math.isfinite(held.t) else math.inf

    # ----------------------------------------------------------------------- IMU step
    def on_imu(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
               std: Mapping[str, float] | None = None, received: float = math.nan
               ) -> StepResult | None:
        """One filter step on an IMU sample (vectors in the IMU frame, rad/s and m/s²).

        Returns None when the sample is dropped (bad stamp) or, with ``filter_rate`` > 0, only
        accumulated for the next step; else the step's result. The same as :meth:`estimate`
        followed by :meth:`finish` (the node publishes the estimate in between, so its latency
        does not include the prediction). ``received`` [s] is the receive time on the clock
        the stamps should follow (the node clock), NaN if unknown: stamps ahead of it are
        named as the cause when steering or speed look stale against them.
        """
        estimate = self.estimate(t, angular_velocity, linear_acceleration, std, received)
        return None if estimate is None else self.finish(estimate)

    def estimate(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
                 std: Mapping[str, float] | None = None, received: float = math.nan
                 ) -> Estimate | None:
        """Run the filter part of :meth:`on_imu`: state and a_y; no LTR or prediction yet.

        Must be followed by :meth:`finish` with the returned estimate before the next sample.
        :attr:`sample_dropped` tells a dropped sample from an accumulated one (both None).
        With input delays the step is that of the oldest IMU sample the delay line completes
        (``max(steering.delay, speed.delay)`` before ``t``, its inputs taken first), None
        while none is complete.
        """
        self.health["imu"].received += 1  # on arrival (with delays: taken later, in order)
        line = self.delay_line
        if line is None:
            return self._take_imu(t, angular_velocity, linear_acceleration, std, received)
        self.sample_dropped = False
        if not math.isfinite(t):
            return self._take_imu(t, angular_velocity, linear_acceleration, std, received)
        if t < line.newest_imu - self.inputs.backward_jump:
            line.clear()  # a time jump: what is held belongs to the old time line
        line.push("imu", t, (angular_velocity, linear_acceleration, std, received))
        for name, moment, value in line.release():
            if name == "steering":
                self._take_steering(moment, value)
            elif name == "speed":
                self._take_speed(moment, value)
            else:
                return self._take_imu(moment, *value)
        return None

    def _take_imu(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
                  std: Mapping[str, float] | None, received: float) -> Estimate | None:
        health = self.health["imu"]
        self.sample_dropped = True
        if not math.isfinite(t):
            health.drop("non-finite stamp", t)
            return None
        dt = t - self._last_imu if math.isfinite(self._last_imu) else math.nan
        if dt <= 0.0:
            if dt < -self.inputs.backward_jump:
                self.reset("time jump backwards", now=t)
            else:
                health.drop("duplicate" if dt == 0.0 else "out-of-order", t)
                return None
        elif dt > 0.0:
            health.observe_step(dt, self.inputs.max_gap)
            if dt > self.inputs.max_gap:
                self.reset("gap")
        self.sample_dropped = False
        health.last_stamp = t
        health.ahead, health.arrival = t - received, received
        self._last_imu = t
        z = self._channels(t, angular_velocity, linear_acceleration)
        if self.inputs.pitch_compensation:
            self._compensate_pitch(dt, linear_acceleration, z)
        step_dt = t - self._last_step if math.isfinite(self._last_step) else math.nan
        rate = self.step_rate
        if rate > 0.0 and math.isfinite(step_dt):
            self._average.add(z, std)
            half_sample = 0.5 * health.period if math.isfinite(health.period) else 0.0
            if step_dt < 1.0 / rate - half_sample:
                return None
            z, std = self._average.mean(self.estimator.config.noise.measurement_std)
            self._average = _Average()
        self._last_step = t
        active, report = self._filter_step(t, step_dt, z, std)
        if not active and math.isfinite(step_dt) and self._at_rest():
            for est in (self.estimator, self.kinematic):
                est.standstill_update(step_dt, z, std)
        return self._estimate(t, active, report, (step_dt, self._speed.value,
                                                  self._steer.value, z, std))

    def _filter_step(self, t: float, dt: float, z: dict[str, float],
                     std: Mapping[str, float] | None) -> tuple[bool, object]:
        """Predict over ``dt`` and update with ``z``, guarded (:mod:`roll_predictor.divergence`).

        Each active filter (3-DOF and kinematic) is updated and checked. A diverged update is
        undone (the update replaces the filter's arrays, so the predicted ones are still at
        hand): what it would have taught the filter is not kept. When the divergence is
        channels the gate re-admitted while others agree with the filter, those channels are
        dropped from the step (counted and named as IMU drops) and the update is redone
        without them; otherwise the filter restarts (a named reset) and the step has no
        estimate. Returns whether the step is active and the report of the filter with the
        larger share.
        """
        if not math.isfinite(dt):
            return False, None
        try:
            if not self._propagate(t, dt):
                if self._coast is not None:  # follows the IMU, not published
                    self._guarded_update(self.estimator, t, z, std)
                return False, None
            reports = [self._guarded_update(est, t, z, std) if est.active else None
                       for est in (self.estimator, self.kinematic)]
        except np.linalg.LinAlgError as exc:
            self._diverged(Divergence("linear algebra", str(exc)), [], self.estimator,
                           self.kinematic)
            return False, None
        if any(isinstance(r, Divergence) for r in reports):
            return False, None
        return True, reports[0] if self.model_blend >= 0.5 else reports[1]

    def _guarded_update(self, est: RollEstimator, t: float, z: dict[str, float],
                        std: Mapping[str, float] | None):
        """Update ``est``; the report, or the :class:`Divergence` it was restarted for."""
        predicted = est.snapshot()
        report = est.update(z, std)
        fault = self._guard.check(est.x, est.P, report)
        if fault is None:
            return report
        est.restore(predicted)
        forget = self._implicated(t, fault)
        if fault.channels and set(report.accepted) - set(fault.channels):
            self.health["imu"].drop("inconsistent channel", t, fault.detail)
            est.forget(forget)
            report = est.update({k: v for k, v in z.items() if k not in fault.channels}, std)
            fault = self._guard.check(est.x, est.P, report)
            if fault is None:
                return report
        self._diverged(fault, forget, est)
        return fault

    def _diverged(self, fault: Divergence, forget: list[int], *filters: RollEstimator) -> None:
        """Restart ``filters`` for ``fault``, forgetting the states ``forget``; count it."""
        self._restart(f"divergence ({fault.kind})", fault.detail)
        for est in filters:
            if est.active:
                est.restart(forget + list(fault.forget))

    def _implicated(self, t: float, fault: Divergence) -> list[int]:
        """Bias states to forget at time ``t`` [s] for ``fault``: those suspected for long."""
        forget = list(fault.forget)
        for i in fault.suspect:
            first, last = self._suspects.get(i, (t, -math.inf))
            first = first if t - last < BIAS_RESET_WINDOW else t
            self._suspects[i] = (first, t)
            if t - first >= BIAS_PERSISTENCE:
                forget.append(i)
                del self._suspects[i]
        return forget

    def finish(self, estimate: Estimate) -> StepResult:
        """Complete ``estimate`` from :meth:`estimate`: prediction, warning level, learning.

        Below ``prediction.min_speed`` (the low-speed estimate of the filter) there is no LTR
        and no prediction: the step stays active with ``prediction`` None.
        """
        est, ltr, prediction = self.estimator, math.nan, None
        if estimate.active and est.active and est.model.speed >= self.predictor.config.min_speed:
            x, p = est.dynamic_state
            speed = est.model.speed
            now = self.predictor.ltr_now(x, p, speed, estimate.steer)
            ltr = now[0]
            prediction = self._predict(estimate.t, x, p, speed, estimate.steer, now)
        level = self.warning.update(estimate.t, prediction)
        learned = self.adaptation.learn(estimate, ltr, est)
        return StepResult(**vars(estimate), ltr=ltr, prediction=prediction,
                          warning_level=level, **learned._asdict())

    def _channels(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray
                  ) -> dict[str, float]:
        """Return the filter's channels in the vehicle frame, without non-finite or implausible.

        A non-finite IMU component spoils only the channels the rotation mixes it into (a NaN
        in ``angular_velocity.y`` leaves yaw and roll rate of an upright IMU intact).
        """
        vectors = (np.asarray(angular_velocity, dtype=float),
                   np.asarray(linear_acceleration, dtype=float))
        omega, acc = (self._rotation @ v for v in vectors)
        z = {"yaw_rate": float(omega[2]), "roll_rate": float(omega[0]),
             "lateral_accel": float(acc[1])}
        health = self.health["imu"]
        for name, value in list(z.items()):
            if not math.isfinite(value):
                value = self._finite_part(name, vectors)
                if value is None:
                    del z[name]
                    health.drop("non-finite channel", t, f"{name} not finite")
                    continue
                z[name] = value
            implausible = self.inputs.plausibility.channel(name, value)
            if implausible:
                del z[name]
                health.drop(f"out-of-range {name}", t, implausible)
        return z

    def _compensate_pitch(self, dt: float, linear_acceleration: np.ndarray,
                          z: dict[str, float]) -> None:
        """Update the IMU pitch and take its yaw share out of the roll gyro (in ``z``).

        Without a finite longitudinal specific force or speed the pitch is held.
        """
        acc_x = float(self._rotation[0] @ np.asarray(linear_acceleration, dtype=float))
        speed, yaw_rate = self._speed.value, z.get("yaw_rate", math.nan)
        if not math.isfinite(yaw_rate):
            return
        pitch = self.pitch.pitch
        if math.isfinite(acc_x) and math.isfinite(speed):
            pitch = self.pitch.update(dt, acc_x, speed, yaw_rate, self._lateral_velocity)
        if "roll_rate" in z:
            z["roll_rate"] = corrected_roll_rate(z["roll_rate"], yaw_rate, pitch)

    def _finite_part(self, name: str, vectors: tuple[np.ndarray, np.ndarray]) -> float | None:
        """Channel ``name`` from the components the rotation uses, None if one is not finite."""
        vector, row = {"yaw_rate": (0, 2), "roll_rate": (0, 0), "lateral_accel": (1, 1)}[name]
        weights, v = self._rotation[row], vectors[vector]
        used = weights != 0.0
        if not np.isfinite(v[used]).all():
            return None
        return float(weights[used] @ v[used])

    def _at_rest(self) -> bool:
        """Inactive at standstill with fresh inputs and a speed of at most half the threshold."""
        limit = 0.5 * self.estimator.config.standstill_speed
        return self.inactive_reason == STANDSTILL and abs(self._speed.value) <= limit

    def _propagate(self, t: float, dt: float) -> bool:
        """Predict the filters the speed calls for; whether any is active.

        The 3-DOF filter runs down to half of ``filter.min_speed``, the kinematic one below
        ``filter.min_speed`` down to standstill; a filter that starts while the other runs
        takes over its state and covariance (no restart from straight ahead mid-drive).
        """
        timeout = self.inputs.input_timeout
        dyn, kin = self.estimator, self.kinematic
        for name in ("steering", "speed"):
            if self.input_age(name, t) > timeout:
                reason = self._stale_reason(name, t)
                if name == "steering" and self._ride_out(t, dt):
                    self.inactive_reason, self.model_blend = reason, math.nan
                else:
                    self._blind(reason)
                return False
        speed, delta = self._speed.value, self._steer.value
        coast = self._coast
        if coast is not None and (self._steer.t > coast.since or not dyn.active
                                  or kin.active):
            if dyn.active:
                coast.end(delta)
            self._coast = coast = None
        was = (dyn.active, kin.active)
        self.model_blend = model_blend(self._low_passed_speed(dt, speed), dyn.config)
        # The kinematic single track turns with tan(delta): r = V tan(delta) / L at low speed
        # (27 deg of road-wheel angle is 8 % more than delta); the same as delta at speed.
        delta = math.tan(delta)
        on_dyn = dyn.predict(dt, speed, delta)
        if coast is not None and on_dyn:
            self._widen(dt)
        if self.model_blend < 1.0:
            on_kin = kin.predict(dt, speed, delta)
        else:
            kin.deactivate()
            on_kin = False
        if on_dyn and on_kin:
            if not was[1] and was[0]:
                kin.take_over(dyn)
            elif not was[0] and was[1]:
                dyn.take_over(kin)
        if not (on_dyn or on_kin):
            self.model_blend = math.nan
            self.inactive_reason = STANDSTILL
            return False
        self.model_blend = self.model_blend if on_dyn and on_kin else float(on_dyn)
        if on_dyn:
            self.adaptation.widen(dyn, dt)
        self.inactive_reason = ""
        return True

    def _blind(self, reason: str) -> None:
        """Stop estimating for ``reason`` (stale or rejected input): both filters inactive."""
        self.inactive_reason = reason
        self.model_blend = math.nan
        self.estimator.deactivate()
        self.kinematic.deactivate()
        self._coast = None

    def _ride_out(self, t: float, dt: float) -> bool:
        """Predict the 3-DOF filter while the steering is stale (a steering outage).

        See :mod:`roll_predictor.steering_coast`. Only while the speed is fresh and the 3-DOF
        filter alone runs; returns whether it does.
        """
        dyn = self.estimator
        if (self.input_age("speed", t) > self.inputs.input_timeout or not dyn.active
                or self.kinematic.active):
            return False
        self._open_coast()
        if not dyn.predict(dt, self._speed.value, self._coast.delta):
            return False
        self._widen(dt)
        return True

    def _open_coast(self) -> None:
        """Start a steering outage at the latest accepted sample, unless one is open."""
        if self._coast is None and self.estimator.active and not self.kinematic.active:
            self._coast = SteeringCoast(self.vehicle, self.estimator, self._steer.value,
                                        self._steer.t)

    def _widen(self, dt: float) -> None:
        """Widen the open outage's steering error over ``dt`` [s] (its random walk)."""
        limits = self.inputs.plausibility
        self._coast.widen(dt, limits.max_steering_rate ** 2 * self.inputs.input_timeout)

    def _stale_reason(self, name: str, t: float) -> str:
        """Why held input ``name`` is stale at IMU time ``t`` [s], the real cause first."""
        ahead = self.health["imu"].ahead
        age = self.input_age(name, t)
        if ahead > self.inputs.input_timeout:
            return (f"IMU stamps {ahead:.3g} s ahead of the clock ({name} {age:.3g} s older "
                    f"than the IMU)")
        health = self.health[name]
        if health.last_drop_stamp > t - age:  # dropped since the newest sample used
            return f"{name} rejected ({health.last_drop})"
        return f"{name} missing or stale"

    def _low_passed_speed(self, dt: float, speed: float) -> float:
        """Return the speed [m/s] low-passed over :data:`BLEND_TIME_CONSTANT` (nan: restart)."""
        if not math.isfinite(self._blend_speed):
            self._blend_speed = speed
        else:
            self._blend_speed += -math.expm1(-dt / BLEND_TIME_CONSTANT) * (
                speed - self._blend_speed)
        return self._blend_speed

    @property
    def step_rate(self) -> float:
        """Filter steps per second (0: one per IMU sample): ``filter.rate``, else automatic.

        With ``filter.rate`` 0 an IMU observed faster than ``4/3`` :data:`AUTO_RATE` is
        averaged to :data:`AUTO_RATE` (the node's diagnostics say so).
        """
        if self.inputs.filter_rate > 0.0:
            return self.inputs.filter_rate
        period = self.health["imu"].period
        return AUTO_RATE if period * AUTO_RATE < 0.75 else 0.0

    @property
    def model_mode(self) -> str:
        """``kinematic``, ``blended`` or ``dynamic`` (the published estimate), ``inactive``."""
        w = self.model_blend
        if math.isnan(w):
            return "inactive"
        return MODEL_MODES[0] if w == 0.0 else MODEL_MODES[2] if w == 1.0 else MODEL_MODES[1]

    def _predict(self, t: float, x: np.ndarray, p: np.ndarray, speed: float, delta: float,
                 now: tuple[float, float]) -> Prediction:
        """Horizon prediction, recomputed at most every ``prediction.period`` of message time.

        ``now`` is the current LTR and its standard deviation (``Predictor.ltr_now``).
        """
        last = self._prediction
        if last is not None and 0.0 <= t - last[0] < self.predictor.config.period - 1e-9:
            return last[1].aged(t - last[0], *now)
        moment_std = self.adaptation.roll_moment_std
        residual = axles = None
        if self.predictor.config.friction == "anchored":
            step = self.predictor.horizon_model(speed).step
            self.anchor.update(t, x, p, step.speed, delta, step.A, step.B, now[0])
            residual, axles = self.anchor.residual, self.anchor.characteristics()
        pred = self.predictor.predict(x, p, speed, delta, self._steer_rate, moment_std, now,
                                      residual, axles)
        self._prediction = (t, pred)
        return pred

    def _estimate(self, t: float, active: bool, report, record: Step) -> Estimate:
        """Return the step's :class:`Estimate` (``report``: the leading filter's update)."""
        _, speed, steer, _, _ = record
        if not active:
            return Estimate(t, False, np.full(4, math.nan), np.full((4, 4), math.nan), math.nan,
                            math.nan, math.nan, (), (), speed, steer, record=record,
                            inactive_reason=self.inactive_reason or "inactive")
        x, p, ay, ay_var, bias, bank = self._published()
        self._lateral_velocity = self._side_velocity(speed, float(x[0]), float(p[0, 0]), ay)
        return Estimate(t, True, x, p, ay, ay_var, report.nis, report.accepted,
                        report.rejected, speed, steer, bias, self.model_blend, *bank, record)

    def _side_velocity(self, speed: float, beta: float, beta_var: float, ay: float
                       ) -> tuple[float, float]:
        """``v_y = V tan(beta)`` [m/s] of the estimate and how well it is known [m/s].

        The filter's own spread, and the tyres' share: the linear tyres' side slip is uncertain
        by about :data:`TYRE_SLIP_SHARE` of the rear axle's slip angle ``m l_f a_y / (L K_r)``
        (the side slip is the rear slip plus the kinematic ``l_r r / V``, which is exact).
        """
        v = self.vehicle
        rear_slip = v.mass * v.cg_to_front_axle * ay / (v.wheelbase * v.rear_cornering_stiffness)
        filter_std = speed / math.cos(beta) ** 2 * math.sqrt(max(beta_var, 0.0))
        return speed * math.tan(beta), math.hypot(filter_std, TYRE_SLIP_SHARE * speed * rear_slip)

    def _published(self) -> tuple[np.ndarray, np.ndarray, float, float, float,
                                  tuple[float, float, float]]:
        """State, covariance, a_y and its variance, accelerometer bias, bank of the estimate.

        The mixture of the 3-DOF and the kinematic filter with the share ``model_blend``:
        mean ``w x_d + (1 - w) x_k``, covariance ``w P_d + (1 - w) P_k`` plus the spread of
        the two means ``w (1 - w) (x_d - x_k)(x_d - x_k)'`` (likewise for the bank, its variance
        and its covariance with the roll). ``bank`` is ``(theta, var, cov(phi, theta))``.
        """
        w = self.model_blend
        parts = [(share, est) for share, est in ((w, self.estimator), (1.0 - w, self.kinematic))
                 if share > 0.0]
        if len(parts) == 1:
            est = parts[0][1]
            return (est.state, est.covariance, *est.lateral_acceleration(), est.accel_bias,
                    est.bank)
        (wd, dyn), (wk, kin) = parts
        xd, xk = dyn.state, kin.state
        diff = xd - xk
        p = wd * dyn.covariance + wk * kin.covariance + wd * wk * np.outer(diff, diff)
        (ay_d, var_d), (ay_k, var_k) = dyn.lateral_acceleration(), kin.lateral_acceleration()
        ay_var = wd * var_d + wk * var_k + wd * wk * (ay_d - ay_k) ** 2
        (bd, bvd, cd), (bk, bvk, ck) = dyn.bank, kin.bank
        spread = wd * wk * (bd - bk)
        bank = (wd * bd + wk * bk, wd * bvd + wk * bvk + spread * (bd - bk),
                wd * cd + wk * ck + spread * diff[3])
        return (wd * xd + wk * xk, p, wd * ay_d + wk * ay_k, ay_var,
                wd * dyn.accel_bias + wk * kin.accel_bias, bank)


def _delay_line(inputs: InputConfig) -> DelayLine | None:
    """Return the delay line of ``inputs``' steering and speed delays (None when both are 0)."""
    delays = {"steering": inputs.steering_delay, "speed": inputs.speed_delay}
    return DelayLine(delays) if any(delays.values()) else None


def _rebuilt(old: RollEstimator, new: RollEstimator) -> RollEstimator:
    """Return ``new`` continuing ``old``'s state where the layout allows (after a change)."""
    if new.n == old.n:
        new.restore(old.snapshot())
    return new
