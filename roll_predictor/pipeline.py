"""Time-aligned sensor samples to estimates, predictions and warnings (the node's core).

:class:`RollPipeline` is what the ROS node, the bag replay and the offline evaluation all run:
it takes timestamped steering, speed and IMU samples (message time, seconds), keeps the latest
steering and speed (zero-order hold), and on each IMU sample predicts the filter over the step
since the previous IMU sample, updates it, propagates the prediction horizon and updates the
warning level. Bad input never reaches the filter: non-finite values, duplicate and out-of-order
stamps are dropped and counted per input; a backward jump larger than ``backward_jump`` (a bag
that loops) and a forward gap beyond ``max_gap`` re-initialise the filter (keeping learned sensor
biases); steering or speed older than ``input_timeout`` in message time make the estimate inactive
instead of propagating on stale data. Below ``filter.min_speed`` the filter blends in its
kinematic low-speed model; it is inactive only at standstill, where the gyro samples update the
gyro biases (:meth:`RollEstimator.standstill_update`).

IMU vectors are given in the IMU frame and rotated into the vehicle frame (x forward, y left,
z up) with the configured mounting rotation (roll, pitch, yaw of the IMU in the vehicle frame).
The steering input is converted to a road-wheel angle as ``(raw - offset) / ratio``.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .estimator import (
    MODEL_MODES,
    EstimatorConfig,
    RollEstimator,
    model_blend,
    roll_moment_noise_psd,
)
from .horizon_anchor import HorizonAnchor
from .load_estimation import FilterHistory, LoadEstimationConfig, Rebuild, relative_change
from .prediction import Prediction, PredictionConfig, Predictor
from .ranges import check_settings, setting
from .roll_adaptation import Learner, make_learner, roll_gradient
from .vehicle import VehicleParams
from .warning import WarningConfig, WarningLogic

INPUTS: tuple[str, ...] = ("imu", "steering", "speed")
#: Time constant [s] of the low-passed speed that sets the 3-DOF filter's share: the share
#: changes smoothly in time, not with every speed sample's noise.
BLEND_TIME_CONSTANT = 0.5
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
        "an IMU stamp this much before the previous one is a time jump (reset), a smaller step "
        "back is an out-of-order sample (dropped)", "s", 0.0, 3600.0, ros=False, default=1.0)
    steer_rate_time_constant: float = setting(
        "low-pass time constant of the steering-rate estimate", "s", 0.0, 10.0, ros=False,
        default=0.1)

    def __post_init__(self) -> None:
        """Validate ranges; ``ValueError`` names the parameter."""
        check_settings(self)


@dataclass
class StepResult:
    """Everything one filter step produces (SI units, radians, seconds).

    ``state`` is ``[beta, r, phi_dot, phi]``; estimates are NaN while ``active`` is False.
    ``ltr``, ``prediction`` (None while inactive) and ``warning_level`` are filled in by
    :meth:`RollPipeline.finish`.
    ``roll_moment_arm`` [m] is the online estimate of h_s with its standard deviation
    ``roll_moment_arm_std`` [m] when load estimation is enabled; when it is disabled it is the
    configured vehicle's h_s and the standard deviation is NaN (not estimated).
    ``load_fraction`` and its ``load_fraction_std`` (0: empty, 1: full load case) are NaN
    when load estimation is disabled. ``accel_bias`` [m/s²] is the filter's lateral
    accelerometer bias state and ``model_blend`` the share of the 3-DOF model in the step's
    model (1 above ``filter.min_speed``, 0 in the kinematic low-speed model; both NaN while
    inactive).
    """

    t: float
    active: bool
    state: np.ndarray
    covariance: np.ndarray
    ay: float
    ay_var: float
    ltr: float
    prediction: Prediction | None
    warning_level: int
    nis: float
    accepted: tuple[str, ...]
    rejected: tuple[str, ...]
    speed: float
    steer: float
    roll_moment_arm: float = math.nan
    roll_moment_arm_std: float = math.nan
    load_fraction: float = math.nan
    load_fraction_std: float = math.nan
    accel_bias: float = math.nan
    model_blend: float = math.nan


@dataclass
class _Held:
    """Latest sample of a held input."""

    t: float = math.nan
    value: float = math.nan


@dataclass
class InputHealth:
    """Per-input counters for diagnostics."""

    received: int = 0
    last_stamp: float = math.nan
    dropped: Counter = field(default_factory=Counter)


class RollPipeline:
    """Estimator, predictor and warning logic behind one time-keeping front."""

    def __init__(self, vehicle: VehicleParams, estimator: EstimatorConfig = EstimatorConfig(),
                 prediction: PredictionConfig = PredictionConfig(),
                 warning: WarningConfig = WarningConfig(),
                 inputs: InputConfig = InputConfig(),
                 load_estimation: LoadEstimationConfig = LoadEstimationConfig()) -> None:
        self.vehicle = vehicle
        self.inputs = inputs
        self.estimator = RollEstimator(vehicle, estimator)
        #: The kinematic low-speed filter (runs below ``filter.min_speed``).
        self.kinematic = RollEstimator(vehicle, estimator, kinematic=True)
        #: Share of the 3-DOF filter in the published estimate (nan while inactive).
        self.model_blend = math.nan
        self._blend_speed = math.nan  # low-passed speed [m/s] of the share
        self.predictor = Predictor(vehicle, prediction, noise=estimator.noise)
        self.warning = WarningLogic(warning)
        self.anchor = HorizonAnchor(self.predictor.axles, prediction.residual_time_constant)
        self._rotation = rotation_matrix(*inputs.imu_rotation)
        self._steer = _Held()
        self._speed = _Held()
        self._steer_rate = 0.0
        self._last_imu = math.nan
        self._prediction: tuple[float, Prediction] | None = None
        self._pending: tuple = (math.nan, {}, None)
        self.health = {name: InputHealth() for name in INPUTS}
        self.resets: Counter = Counter()
        self.inactive_reason = "waiting for inputs"
        # --- load estimation (roll_predictor.load_estimation): None when disabled ---
        self.load: Learner | None = make_learner(load_estimation, vehicle, estimator.mounting)
        self._load_t = math.nan  # time of the last sample fed to the load estimator
        self._load_fed_back = math.nan  # time the vehicle was last fed back
        self._history = FilterHistory(load_estimation.max_rebuild_time)
        self.rebuild: Rebuild | None = None  # the incremental rebuild in progress
        self.rebuild_replayed = 0  # filter steps the rebuild replayed in the last step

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
        if vehicle is not None or estimator is not None:
            self.rebuild = None  # built for the previous vehicle (_feed_back starts anew)
            old = self.estimator
            self.vehicle = vehicle or self.vehicle
            self.estimator = RollEstimator(self.vehicle, estimator or old.config)
            self.kinematic = _rebuilt(self.kinematic, RollEstimator(
                self.vehicle, self.estimator.config, kinematic=True))
            if self.estimator.n == old.n:
                self.estimator.x, self.estimator.P = old.x.copy(), old.P.copy()
                self.estimator.active = old.active
                self.estimator.model = None
        if vehicle is not None or estimator is not None or prediction is not None:
            self.predictor = Predictor(self.vehicle, prediction or self.predictor.config,
                                       noise=self.estimator.config.noise)
            self._prediction = None
            self.anchor = HorizonAnchor(self.predictor.axles,
                                        self.predictor.config.residual_time_constant)
        if warning is not None:
            self.warning = WarningLogic(warning)
        if inputs is not None:
            self.inputs = inputs
            self._rotation = rotation_matrix(*inputs.imu_rotation)
        if load_estimation is not None and self.load is not None:
            self.load.config = load_estimation

    def reset(self, reason: str, now: float | None = None) -> None:
        """Re-initialise filter and warning logic (keeping sensor biases); count the reason.

        ``now`` [s], after a jump back in time: held steering or speed stamped later than it
        are dropped, else they would look fresh until their stamps are reached again.
        """
        self.resets[reason] += 1
        self.estimator.reset(keep_biases=True)
        self.kinematic.reset(keep_biases=True)
        self.anchor.reset()
        self.warning.reset()
        self._last_imu = math.nan
        self._prediction = None
        if now is not None:
            if self._steer.t > now:
                self._steer, self._steer_rate = _Held(), 0.0
            if self._speed.t > now:
                self._speed = _Held()
        self.inactive_reason = f"reset: {reason}"
        self.model_blend = self._blend_speed = math.nan
        if self.load is not None:
            self.load.restart()
            self.rebuild = None

    # ----------------------------------------------------------------------- held inputs
    def _accept_held(self, name: str, held: _Held, t: float, value: float) -> bool:
        health = self.health[name]
        health.received += 1
        if not (math.isfinite(t) and math.isfinite(value)):
            health.dropped["non-finite"] += 1
            return False
        if math.isfinite(held.t) and t <= held.t:
            if t < held.t - self.inputs.backward_jump:
                held.t = math.nan  # time jump: start this input afresh
            else:
                health.dropped["duplicate" if t == held.t else "out-of-order"] += 1
                return False
        health.last_stamp = t
        return True

    def on_steering(self, t: float, raw: float) -> bool:
        """Steering sample at message time ``t`` [s], raw units; returns whether it was used."""
        if not self._accept_held("steering", self._steer, t, raw):
            return False
        delta = (raw - self.inputs.steering_offset) / self.inputs.steering_ratio
        if math.isfinite(self._steer.t):
            dt = t - self._steer.t
            rate = (delta - self._steer.value) / dt
            alpha = dt / (dt + self.inputs.steer_rate_time_constant)
            self._steer_rate += alpha * (rate - self._steer_rate)
        self._steer = _Held(t, delta)
        return True

    def on_speed(self, t: float, speed: float) -> bool:
        """Forward speed sample [m/s] at message time ``t`` [s]; returns whether it was used."""
        if not self._accept_held("speed", self._speed, t, speed):
            return False
        if abs(speed) > 100.0:
            self.health["speed"].dropped["out-of-range"] += 1
            return False
        self._speed = _Held(t, speed)
        return True

    def input_age(self, name: str, now: float) -> float:
        """Age [s] of the latest steering or speed sample at time ``now`` (inf if none)."""
        held = self._steer if name == "steering" else self._speed
        return now - held.t if math.isfinite(held.t) else math.inf

    # ----------------------------------------------------------------------- IMU step
    def on_imu(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
               std: Mapping[str, float] | None = None) -> StepResult | None:
        """One filter step on an IMU sample (vectors in the IMU frame, rad/s and m/s²).

        Returns None when the sample is dropped (bad stamp), else the step's result. The same
        as :meth:`estimate` followed by :meth:`finish` (the node publishes the estimate in
        between, so its latency does not include the prediction).
        """
        step = self.estimate(t, angular_velocity, linear_acceleration, std)
        return None if step is None else self.finish(step)

    def estimate(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
                 std: Mapping[str, float] | None = None) -> StepResult | None:
        """Run the filter part of :meth:`on_imu`: state and a_y; no LTR or prediction yet.

        Must be followed by :meth:`finish` with the returned step before the next sample.
        """
        health = self.health["imu"]
        health.received += 1
        if not math.isfinite(t):
            health.dropped["non-finite stamp"] += 1
            return None
        dt = t - self._last_imu if math.isfinite(self._last_imu) else math.nan
        if dt <= 0.0:
            if dt < -self.inputs.backward_jump:
                self.reset("time jump backwards", now=t)
                dt = math.nan
            else:
                health.dropped["duplicate" if dt == 0.0 else "out-of-order"] += 1
                return None
        elif dt > self.inputs.max_gap:
            self.reset("gap")
            dt = math.nan
        health.last_stamp = t
        self._last_imu = t
        z = self._channels(angular_velocity, linear_acceleration)
        active = math.isfinite(dt) and self._propagate(t, dt)
        report = self._update(z, std) if active else None
        if not active and math.isfinite(dt) and self._at_rest():
            for est in (self.estimator, self.kinematic):
                est.standstill_update(dt, z, std)
        self._pending = (dt, z, std)
        return self._result(t, active, report)

    def finish(self, step: StepResult) -> StepResult:
        """Complete a step from :meth:`estimate`: prediction, warning level, load learning.

        Below ``prediction.min_speed`` (the low-speed estimate of the filter) there is no LTR
        and no prediction: the step stays active with ``prediction`` None.
        """
        est = self.estimator
        if step.active and est.active and est.model.speed >= self.predictor.config.min_speed:
            x, p = self.estimator.dynamic_state
            speed = self.estimator.model.speed
            now = self.predictor.ltr_now(x, p, speed, step.steer)
            step.ltr = now[0]
            step.prediction = self._predict(step.t, x, p, speed, step.steer, now)
        step.warning_level = self.warning.update(step.t, step.prediction)
        self._learn_load(step.t, *self._pending, step)
        return step

    # ----------------------------------------------------------------------- load estimation
    def _learn_load(self, t: float, dt: float, z: Mapping[str, float],
                    std: Mapping[str, float] | None, step: StepResult) -> None:
        """Feed the load estimator after an accepted update; feed the vehicle back."""
        load = self.load
        if load is None:
            step.roll_moment_arm = self.vehicle.roll_moment_arm
            return
        self.rebuild_replayed = 0
        if not (step.active and self.estimator.active):  # learning needs the 3-DOF filter
            load.restart()
            self._history.drop()
            self.rebuild = None
            self._load_t = math.nan
        else:
            record = (dt, self._speed.value, self._steer.value, z, std)  # z: fresh per step
            self._history.record(record)
            self._advance_rebuild(record)
            if {"roll_rate", "lateral_accel"} <= set(step.accepted):
                if math.isfinite(self._load_t):
                    load.update(t - self._load_t, z["roll_rate"], z["lateral_accel"],
                                step.speed, step.ltr)
                self._load_t = t
            if self._may_checkpoint(step):
                self._history.checkpoint(self.estimator)
            self._feed_back(t)
        step.roll_moment_arm = load.roll_moment_arm
        step.roll_moment_arm_std = load.roll_moment_arm_std
        step.load_fraction = load.load_fraction
        step.load_fraction_std = load.load_fraction_std

    def _may_checkpoint(self, step: StepResult) -> bool:
        """Whether this step's filter state may become the rebuild checkpoint.

        Only without lateral excitation (the model-dependent states are then close to straight
        ahead whatever the vehicle), and only once the learner is ``settled`` (its h_s or
        roll-gradient uncertainty within ``checkpoint_std``): until then the accelerometer bias
        the filter learns depends on a vehicle that may be wrong, so the checkpoint stays where
        it was, at the start of the drive, or, once that is older than ``max_rebuild_time``
        (dropped), the next unexcited step. Never during a rebuild: the live state then still
        carries what the old vehicle taught it.
        """
        load = self.load
        if self.rebuild is not None:  # the live state is not rebuilt yet
            return False
        if load.excited or abs(step.ay) >= load.config.min_lateral_excitation:
            return False
        return self._history.state is None or load.settled

    def _feed_back(self, t: float) -> None:
        """Every ``update_period`` [s] swap in the learned vehicle if it changed enough."""
        cfg = self.load.config
        if math.isfinite(self._load_fed_back) and t - self._load_fed_back < cfg.update_period:
            return
        self._load_fed_back = t
        vehicle = self.load.vehicle()
        if relative_change(self.vehicle, vehicle) > cfg.min_relative_change:
            change = abs(roll_gradient(vehicle) / roll_gradient(self.vehicle) - 1.0)
            rebuilding = self.rebuild is not None
            self.configure(vehicle=vehicle)  # cancels a rebuild in progress
            if (change > cfg.rebuild_change or rebuilding) and self._history.state is not None:
                self.rebuild = Rebuild(self.estimator.twin(), self._history,
                                       cfg.rebuild_steps_per_update)

    def _advance_rebuild(self, record: tuple) -> None:
        """Give the live step to the rebuild in progress and replay a bounded share of it.

        At most ``rebuild_steps_per_update`` recorded steps per live step; once the shadow
        filter has caught up, its state and covariance replace the live filter's.
        """
        rebuild = self.rebuild
        if rebuild is None:
            return
        rebuild.push(record)
        rebuild.steps_per_update = self.load.config.rebuild_steps_per_update
        done = rebuild.advance(self._roll_moment_noise)
        self.rebuild_replayed = rebuild.replayed
        if done:
            shadow, live = rebuild.shadow, self.estimator
            live.x, live.P = shadow.x, shadow.P
            self.rebuild = None

    def _channels(self, angular_velocity: np.ndarray, linear_acceleration: np.ndarray
                  ) -> dict[str, float]:
        omega = self._rotation @ np.asarray(angular_velocity, dtype=float)
        acc = self._rotation @ np.asarray(linear_acceleration, dtype=float)
        z = {"yaw_rate": omega[2], "roll_rate": omega[0], "lateral_accel": acc[1]}
        bad = [k for k, v in z.items() if not math.isfinite(v)]
        if bad:
            self.health["imu"].dropped["non-finite channel"] += 1
        return {k: float(v) for k, v in z.items() if k not in bad}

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
                self.inactive_reason = f"{name} missing or stale"
                dyn.active = kin.active = False
                self.model_blend = math.nan
                return False
        speed, delta = self._speed.value, self._steer.value
        was = (dyn.active, kin.active)
        self.model_blend = model_blend(self._low_passed_speed(dt, speed), dyn.config)
        on_dyn = dyn.predict(dt, speed, delta)
        if self.model_blend < 1.0:
            on_kin = kin.predict(dt, speed, delta)
        else:
            kin.active, on_kin = False, False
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
        if self.load is not None and on_dyn:
            self._roll_moment_noise(dyn, dt)
        self.inactive_reason = ""
        return True

    def _low_passed_speed(self, dt: float, speed: float) -> float:
        """Return the speed [m/s] low-passed over :data:`BLEND_TIME_CONSTANT` (nan: restart)."""
        if not math.isfinite(self._blend_speed):
            self._blend_speed = speed
        else:
            self._blend_speed += -math.expm1(-dt / BLEND_TIME_CONSTANT) * (
                speed - self._blend_speed)
        return self._blend_speed

    def _update(self, z: Mapping[str, float], std: Mapping[str, float] | None):
        """Update the active filters; the report of the one with the larger share."""
        reports = [est.update(z, std) if est.active else None
                   for est in (self.estimator, self.kinematic)]
        return reports[0] if self.model_blend >= 0.5 else reports[1]

    @property
    def model_mode(self) -> str:
        """``kinematic``, ``blended`` or ``dynamic`` (the published estimate), ``inactive``."""
        w = self.model_blend
        if math.isnan(w):
            return "inactive"
        return MODEL_MODES[0] if w == 0.0 else MODEL_MODES[2] if w == 1.0 else MODEL_MODES[1]

    def _roll_moment_noise(self, est: RollEstimator, dt: float) -> None:
        """Widen filter ``est`` for the uncertain roll moment over the last step ``dt`` [s].

        The load estimate's roll-moment standard deviation as white roll-moment noise of the
        same stationary roll variance (:func:`roll_predictor.estimator.roll_moment_noise_psd`);
        it acts only in turns (``a_y + g phi`` != 0), so straight driving is unchanged.
        """
        est.add_roll_moment_noise(roll_moment_noise_psd(
            self.vehicle, self.load.roll_moment_std, est.specific_force()), dt)

    def _predict(self, t: float, x: np.ndarray, p: np.ndarray, speed: float, delta: float,
                 now: tuple[float, float]) -> Prediction:
        """Horizon prediction, recomputed at most every ``prediction.period`` of message time.

        ``now`` is the current LTR and its standard deviation (``Predictor.ltr_now``).
        """
        last = self._prediction
        if last is not None and 0.0 <= t - last[0] < self.predictor.config.period - 1e-9:
            return last[1].aged(t - last[0], *now)
        moment_std = 0.0 if self.load is None else self.load.roll_moment_std
        residual = axles = None
        if self.predictor.config.friction == "anchored":
            step = self.predictor.horizon_model(speed).step
            self.anchor.update(t, x, p, step.speed, delta, step.A, step.B, now[0])
            residual, axles = self.anchor.residual, self.anchor.characteristics()
        pred = self.predictor.predict(x, p, speed, delta, self._steer_rate, moment_std, now,
                                      residual, axles)
        self._prediction = (t, pred)
        return pred

    def _result(self, t: float, active: bool, report) -> StepResult:
        if not active:
            nan4 = np.full(4, math.nan)
            return StepResult(t, False, nan4, np.full((4, 4), math.nan), math.nan, math.nan,
                              math.nan, None, 0, math.nan, (), (), self._speed.value,
                              self._steer.value)
        x, p, ay, ay_var, bias = self._published()
        return StepResult(t, True, x, p, ay, ay_var, math.nan, None, 0, report.nis,
                          report.accepted, report.rejected, self._speed.value,
                          self._steer.value, accel_bias=bias, model_blend=self.model_blend)

    def _published(self) -> tuple[np.ndarray, np.ndarray, float, float, float]:
        """State, covariance, a_y and its variance, accelerometer bias of the estimate.

        The mixture of the 3-DOF and the kinematic filter with the share ``model_blend``:
        mean ``w x_d + (1 - w) x_k``, covariance ``w P_d + (1 - w) P_k`` plus the spread of
        the two means ``w (1 - w) (x_d - x_k)(x_d - x_k)'``.
        """
        w = self.model_blend
        parts = [(share, est) for share, est in ((w, self.estimator), (1.0 - w, self.kinematic))
                 if share > 0.0]
        if len(parts) == 1:
            est = parts[0][1]
            return (est.state, est.covariance, *est.lateral_acceleration(), est.accel_bias)
        (wd, dyn), (wk, kin) = parts
        xd, xk = dyn.state, kin.state
        diff = xd - xk
        p = wd * dyn.covariance + wk * kin.covariance + wd * wk * np.outer(diff, diff)
        (ay_d, var_d), (ay_k, var_k) = dyn.lateral_acceleration(), kin.lateral_acceleration()
        ay_var = wd * var_d + wk * var_k + wd * wk * (ay_d - ay_k) ** 2
        return (wd * xd + wk * xk, p, wd * ay_d + wk * ay_k, ay_var,
                wd * dyn.accel_bias + wk * kin.accel_bias)


def _rebuilt(old: RollEstimator, new: RollEstimator) -> RollEstimator:
    """Return ``new`` continuing ``old``'s state where the layout allows (after a change)."""
    if new.n == old.n:
        new.x, new.P, new.active = old.x.copy(), old.P.copy(), old.active
    return new
