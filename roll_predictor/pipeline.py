"""The wiring of the stages: inputs -> estimation -> learning -> prediction -> warning.

:class:`RollPipeline` is what the ROS node, the bag replay and the offline evaluation all run.
Its input stage (:class:`roll_predictor.inputs.Inputs`, :attr:`RollPipeline.inputs`) holds the
latest steering and speed (message time, seconds; zero-order hold), accepts or drops every
sample by stamp, value and plausibility (counted per input in its ``health``), rotates the IMU
vectors into the vehicle frame, puts late-stamped inputs back in order (input delays) and
averages the IMU samples between filter steps (``filter.rate``). On each filter step the
pipeline then predicts the filter over the step since the previous one and updates it, lets the
learner learn, propagates the prediction horizon and updates the warning level.

Estimation step: a backward jump of the IMU stamps larger than ``backward_jump`` (a bag that
loops) and a forward gap beyond ``max_gap`` re-initialise the filter (keeping learned sensor
biases); steering or speed older than ``input_timeout`` in message time make the estimate
inactive instead of propagating on stale data, except that the 3-DOF filter rides out a
steering outage (:mod:`roll_predictor.estimation.steering_coast`). A filter that diverges anyway
(:mod:`roll_predictor.estimation.divergence`) is reset and the reset named. A step without an
estimate for any reason but standstill publishes the warning level
:data:`roll_predictor.prediction.warning.UNAVAILABLE` (:attr:`StepResult.published_level`).
Below ``filter.min_speed`` the filter blends in its kinematic low-speed model; it is inactive
only at standstill, where the gyro samples update the gyro biases
(:meth:`RollEstimator.standstill_update`). The yaw rate a pitched IMU (road grade, mount tilt)
mixes into the roll gyro is taken out (:mod:`roll_predictor.estimation.imu_pitch`), the pitch
followed with the estimate's side velocity. The steering enters the filters as ``tan`` of the
road-wheel angle (the kinematic single track).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .estimation.divergence import BIAS_PERSISTENCE, BIAS_RESET_WINDOW, Divergence, DivergenceGuard
from .estimation.estimate import Estimate, Step
from .estimation.estimator import MODEL_MODES, EstimatorConfig, RollEstimator, model_blend
from .estimation.imu_pitch import ImuPitch, corrected_roll_rate
from .estimation.steering_coast import SteeringCoast
from .inputs import InputConfig, Inputs
from .learning.adaptation import Adaptation, NoAdaptation, make_adaptation
from .learning.roll_adaptation import Learner
from .learning.settings import LoadEstimationConfig
from .model.vehicle import VehicleParams
from .prediction.anchor import HorizonAnchor
from .prediction.horizon import Prediction, PredictionConfig, Predictor
from .prediction.warning import UNAVAILABLE, WarningConfig, WarningLogic

#: Time constant [s] of the low-passed speed that sets the 3-DOF filter's share: the share
#: changes smoothly in time, not with every speed sample's noise.
BLEND_TIME_CONSTANT = 0.5
#: Share of the rear tyres' slip angle by which the estimated side slip is uncertain (the
#: linear tyres' error; it limits how far the IMU pitch follows in a turn, :mod:`.imu_pitch`).
TYRE_SLIP_SHARE = 0.3
#: Inactive reason at standstill (below ``filter.standstill_speed``).
STANDSTILL = "speed below minimum (standstill)"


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


@dataclass
class StepResult(Estimate):
    """Everything one filter step produces: its :class:`Estimate` completed by ``finish``.

    ``ltr`` and ``prediction`` are NaN and None while inactive or below
    ``prediction.min_speed``. ``roll_moment_arm`` [m] is the online estimate of h_s with its
    standard deviation ``roll_moment_arm_std`` [m] when load estimation is enabled; when it is
    disabled it is the configured vehicle's h_s and the standard deviation is NaN (not
    estimated). ``load_fraction`` and its ``load_fraction_std`` are always NaN: the
    roll-gradient learner has no load model; they keep ``~/roll_moment_arm``'s layout.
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


class RollPipeline:
    """Estimator, predictor and warning logic behind one time-keeping front."""

    def __init__(self, vehicle: VehicleParams, estimator: EstimatorConfig = EstimatorConfig(),
                 prediction: PredictionConfig = PredictionConfig(),
                 warning: WarningConfig = WarningConfig(),
                 inputs: InputConfig = InputConfig(),
                 load_estimation: LoadEstimationConfig = LoadEstimationConfig()) -> None:
        check_min_speeds(estimator, prediction)
        self.vehicle = vehicle
        #: The input stage: held inputs, IMU stamps and channels, health, delays.
        self.inputs = Inputs(inputs, self._standstill_speed, self._open_coast)
        self.estimator = RollEstimator(vehicle, estimator)
        #: The kinematic low-speed filter (runs below ``filter.min_speed``).
        self.kinematic = RollEstimator(vehicle, estimator, kinematic=True)
        #: Share of the 3-DOF filter in the published estimate (nan while inactive).
        self.model_blend = math.nan
        self._blend_speed = math.nan  # low-passed speed [m/s] of the share
        self.predictor = Predictor(vehicle, prediction, noise=estimator.noise)
        self.warning = WarningLogic(warning, inputs.backward_jump)
        self.anchor = HorizonAnchor(self.predictor.axles, prediction.residual_time_constant)
        self._guard = DivergenceGuard(vehicle, inputs.plausibility, self.estimator.n)
        #: Pitch of the IMU above the horizontal (grade and mount tilt, :mod:`.imu_pitch`).
        self.pitch = ImuPitch()
        self._lateral_velocity = (0.0, 0.0)  # v_y and its std [m/s] of the latest estimate
        self.sample_dropped = False  # whether estimate() dropped its sample
        self.last_reset = ""  # why the filter was last reset, with the detail
        # bias state -> (first, last) time of the current episode of divergences implicating it
        self._suspects: dict[int, tuple[float, float]] = {}
        self._coast: SteeringCoast | None = None  # the steering outage the filter rides out
        self._prediction: tuple[float, Prediction] | None = None
        self.resets: Counter = Counter()
        self.inactive_reason = "waiting for inputs"
        #: Load estimation or roll adaptation (:mod:`roll_predictor.adaptation`).
        self.adaptation: Adaptation | NoAdaptation = make_adaptation(
            load_estimation, vehicle, estimator, self._swap_vehicle)

    @property
    def load(self) -> Learner | None:
        """The learner of load estimation or roll adaptation, None when disabled."""
        return self.adaptation.learner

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
            self.inputs.reconfigure(inputs)
            self.warning.backward_jump = inputs.backward_jump
        if warning is not None:
            self.warning = WarningLogic(warning, self.inputs.config.backward_jump)
        self._guard = DivergenceGuard(self.vehicle, self.inputs.config.plausibility,
                                      self.estimator.n)
        if load_estimation is not None:
            self.adaptation.reconfigure(load_estimation)

    def _standstill_speed(self) -> float:
        """Return ``filter.standstill_speed`` [m/s] of the current filter (copies follow it)."""
        return self.estimator.config.standstill_speed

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
        self.inputs.restart(now)
        self.pitch.reset()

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
    def on_steering(self, t: float, raw: float) -> bool:
        """Steering sample at message time ``t`` [s], raw units (:meth:`Inputs.on_steering`)."""
        return self.inputs.on_steering(t, raw)

    def on_speed(self, t: float, speed: float) -> bool:
        """Forward speed sample [m/s] at message time ``t`` [s] (:meth:`Inputs.on_speed`)."""
        return self.inputs.on_speed(t, speed)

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
        self.sample_dropped = False
        taken = self.inputs.arrive_imu(t, (angular_velocity, linear_acceleration, std, received))
        return None if taken is None else self._take_imu(taken[0], *taken[1])

    def _take_imu(self, t: float, angular_velocity: np.ndarray, linear_acceleration: np.ndarray,
                  std: Mapping[str, float] | None, received: float) -> Estimate | None:
        inputs = self.inputs
        self.sample_dropped = True
        stamp = inputs.imu_step(t)
        if stamp is None:
            return None
        dt, reset = stamp
        if reset:
            self.reset(reset, now=t if dt < 0.0 else None)
        self.sample_dropped = False
        inputs.take_imu_stamp(t, received)
        z = inputs.channels(t, angular_velocity, linear_acceleration)
        if inputs.config.pitch_compensation:
            self._compensate_pitch(dt, linear_acceleration, z)
        step = inputs.filter_step(t, z, std, self.estimator.config.noise.measurement_std)
        if step is None:
            return None
        step_dt, z, std = step
        active, report = self._filter_step(t, step_dt, z, std)
        if not active and math.isfinite(step_dt) and self._at_rest():
            for est in (self.estimator, self.kinematic):
                est.standstill_update(step_dt, z, std)
        return self._estimate(t, active, report, (step_dt, inputs.speed.value,
                                                  inputs.steer.value, z, std))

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
        predicted = est.prior()
        report = est.update(z, std)
        fault = self._guard.check(est.x, est.P, report)
        if fault is None:
            return report
        est.restore(predicted)
        forget = self._implicated(t, fault)
        if fault.channels and set(report.accepted) - set(fault.channels):
            self.inputs.health["imu"].drop("inconsistent channel", t, fault.detail)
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

    def _compensate_pitch(self, dt: float, linear_acceleration: np.ndarray,
                          z: dict[str, float]) -> None:
        """Update the IMU pitch and take its yaw share out of the roll gyro (in ``z``).

        Without a finite longitudinal specific force or speed the pitch is held.
        """
        acc_x = self.inputs.forward_specific_force(linear_acceleration)
        speed, yaw_rate = self.inputs.speed.value, z.get("yaw_rate", math.nan)
        if not math.isfinite(yaw_rate):
            return
        pitch = self.pitch.pitch
        if math.isfinite(acc_x) and math.isfinite(speed):
            pitch = self.pitch.update(dt, acc_x, speed, yaw_rate, self._lateral_velocity)
        if "roll_rate" in z:
            z["roll_rate"] = corrected_roll_rate(z["roll_rate"], yaw_rate, pitch)

    def _at_rest(self) -> bool:
        """Inactive at standstill with fresh inputs and a speed of at most half the threshold."""
        limit = 0.5 * self.estimator.config.standstill_speed
        return self.inactive_reason == STANDSTILL and abs(self.inputs.speed.value) <= limit

    def _propagate(self, t: float, dt: float) -> bool:
        """Predict the filters the speed calls for; whether any is active.

        The 3-DOF filter runs down to half of ``filter.min_speed``, the kinematic one below
        ``filter.min_speed`` down to standstill; a filter that starts while the other runs
        takes over its state and covariance (no restart from straight ahead mid-drive).
        """
        timeout = self.inputs.config.input_timeout
        dyn, kin = self.estimator, self.kinematic
        for name in ("steering", "speed"):
            if self.inputs.age(name, t) > timeout:
                reason = self.inputs.stale_reason(name, t)
                if name == "steering" and self._ride_out(t, dt):
                    self.inactive_reason, self.model_blend = reason, math.nan
                else:
                    self._blind(reason)
                return False
        speed, delta = self.inputs.speed.value, self.inputs.steer.value
        coast = self._coast
        if coast is not None and (self.inputs.steer.t > coast.since or not dyn.active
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
        if (self.inputs.age("speed", t) > self.inputs.config.input_timeout or not dyn.active
                or self.kinematic.active):
            return False
        self._open_coast()
        if not dyn.predict(dt, self.inputs.speed.value, self._coast.delta):
            return False
        self._widen(dt)
        return True

    def _open_coast(self) -> None:
        """Start a steering outage at the latest accepted sample, unless one is open."""
        if self._coast is None and self.estimator.active and not self.kinematic.active:
            self._coast = SteeringCoast(self.vehicle, self.estimator, self.inputs.steer.value,
                                        self.inputs.steer.t)

    def _widen(self, dt: float) -> None:
        """Widen the open outage's steering error over ``dt`` [s] (its random walk)."""
        limits = self.inputs.config.plausibility
        self._coast.widen(dt, limits.max_steering_rate ** 2 * self.inputs.config.input_timeout)

    def _low_passed_speed(self, dt: float, speed: float) -> float:
        """Return the speed [m/s] low-passed over :data:`BLEND_TIME_CONSTANT` (nan: restart)."""
        if not math.isfinite(self._blend_speed):
            self._blend_speed = speed
        else:
            self._blend_speed += -math.expm1(-dt / BLEND_TIME_CONSTANT) * (
                speed - self._blend_speed)
        return self._blend_speed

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
        pred = self.predictor.predict(x, p, speed, delta, self.inputs.steer_rate, moment_std, now,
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
        wd = self.model_blend
        if wd >= 1.0 or wd <= 0.0:  # one filter alone
            est = self.estimator if wd >= 1.0 else self.kinematic
            return (est.state, est.covariance, *est.lateral_acceleration(), est.accel_bias,
                    est.bank)
        wk, dyn, kin = 1.0 - wd, self.estimator, self.kinematic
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


def _rebuilt(old: RollEstimator, new: RollEstimator) -> RollEstimator:
    """Return ``new`` continuing ``old``'s state where the layout allows (after a change)."""
    if new.n == old.n:
        new.restore(old.snapshot())
    return new
