"""Online adaptation of the filter's vehicle: the learner, its feedback and the filter rebuild.

:func:`make_adaptation` gives the pipeline one small interface, whether learning is on or not:

- :meth:`Adaptation.widen` adds the roll-moment noise of the learner's uncertainty after a
  3-DOF prediction;
- :meth:`Adaptation.learn` feeds the learner (:class:`.roll_adaptation.RollAdaptation`) after a
  step, keeps the checkpoint and the steps since
  (:class:`FilterHistory`), swaps in the learned vehicle every ``update_period`` when it changed
  enough, and then rebuilds the filter a bounded number of steps per live step
  (:class:`Rebuild`); it returns what the step publishes about the roll moment;
- :meth:`Adaptation.restart` and :meth:`Adaptation.cancel` follow a filter reset and a new
  vehicle or filter configuration.

:class:`NoAdaptation` is the same interface with learning off (``load_estimation.enabled``
false, or no roll-rate gyro on the sprung mass to learn from): no extra noise, the configured
vehicle's h_s, nothing learned; :attr:`NoAdaptation.reason` says why.

Plain Python/numpy, no rclpy. Times in seconds, the roll-moment arm in metres.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Callable, NamedTuple

from ..estimation.estimate import Estimate, Step
from ..estimation.estimator import (
    EstimatorConfig,
    FilterState,
    RollEstimator,
    roll_moment_noise_psd,
)
from ..model.vehicle import FIELD_NAMES, VehicleParams
from .roll_adaptation import Learner, make_learner, roll_gradient
from .settings import LoadEstimationConfig

#: Why :class:`NoAdaptation` learns nothing: switched off.
DISABLED = "disabled (load_estimation.enabled false): configured vehicle"
#: Why :class:`NoAdaptation` learns nothing: no roll-rate gyro on the sprung mass.
NO_ROLL_GYRO = ("not learning: needs the roll-rate gyro on the sprung mass (imu.mounting body "
                "or gravity_compensated, imu.use_roll_rate true); configured vehicle")

#: Swaps the pipeline's vehicle and returns its new live 3-DOF filter.
Reconfigure = Callable[[VehicleParams], RollEstimator]


class Learned(NamedTuple):
    """What a step publishes about the roll moment (NaN: not estimated).

    ``roll_moment_arm`` [m] is h_s (learned, or the configured one with learning off) with its
    standard deviation; ``load_fraction`` and its standard deviation are NaN: the learner adapts
    the configured truck's roll parameters and has no load cases to interpolate between.
    """

    roll_moment_arm: float
    roll_moment_arm_std: float = math.nan
    load_fraction: float = math.nan
    load_fraction_std: float = math.nan


def relative_change(old: VehicleParams, new: VehicleParams) -> float:
    """Largest relative change of any field between two vehicles."""
    return max(abs(getattr(new, n) - getattr(old, n)) / max(abs(getattr(old, n)), 1e-9)
               for n in FIELD_NAMES)


class FilterHistory:
    """Checkpoint of the main filter at an unexcited step plus the samples since.

    A filter built for a new vehicle resumes from the checkpoint
    (:meth:`roll_predictor.estimator.RollEstimator.resume`); replaying the recorded steps on it
    (:class:`Rebuild`: predict and update, nothing else) gives the estimate a filter configured
    with that vehicle from the checkpoint on would have had. The checkpoint's model-dependent
    states (side slip, yaw and roll, tyre-force disturbances) restart with the filter's initial
    covariance, the sensor biases keep their learned mean and covariance.

    Which steps may become the checkpoint is the caller's choice (:class:`Adaptation` takes the
    last unexcited step once the learner is trusted, and before that keeps the first one: the
    accelerometer bias a filter learns with a wrong vehicle is wrong too, and it is only weakly
    observable afterwards).
    """

    def __init__(self, max_time: float) -> None:
        self.max_time = max_time
        self.state: FilterState | None = None
        self.steps: list[Step] = []
        self._span = 0.0

    def checkpoint(self, estimator: RollEstimator) -> None:
        """Remember the filter's state and covariance now; forget older steps."""
        self.state = estimator.snapshot()
        self.steps.clear()
        self._span = 0.0

    def record(self, step: Step) -> None:
        """Record one filter step after the checkpoint (dropped once too long).

        ``step`` is kept as given: its channel dict must not change afterwards.
        """
        if self.state is None:
            return
        self._span += step[0]
        if self._span > self.max_time:
            self.drop()
            return
        self.steps.append(step)

    def drop(self) -> None:
        """Forget the checkpoint (after a filter reset or a too long excitation)."""
        self.state = None
        self.steps.clear()


class Rebuild:
    """Incremental rebuild: a shadow filter replays the history a few steps per live step.

    The shadow resumes from the checkpoint of a :class:`FilterHistory` (built with the new
    vehicle) with a copy of the steps recorded since; every live filter step is appended
    (:meth:`push`) and :meth:`advance` replays at most ``steps_per_update`` of the queue. When
    the queue is empty the shadow has processed exactly the live filter's steps and its state
    replaces the live one. The backlog of ``B`` steps shrinks by ``steps_per_update - 1`` per
    live step, so the rebuild takes ``B / (steps_per_update - 1)`` live steps: the same time
    [s] at any IMU rate, and a per-step cost that does not grow with it.
    """

    def __init__(self, shadow: RollEstimator, history: FilterHistory,
                 steps_per_update: int) -> None:
        if history.state is None:
            raise ValueError("Rebuild needs a checkpoint (FilterHistory.state is None)")
        shadow.resume(history.state)
        self.shadow = shadow
        self.queue: deque[Step] = deque(history.steps)
        self.steps_per_update = int(steps_per_update)
        self.replayed = 0  # steps replayed by the last advance()

    def push(self, step: Step) -> None:
        """Append one live filter step (as :meth:`FilterHistory.record` takes it)."""
        self.queue.append(step)

    @property
    def done(self) -> bool:
        """Whether the shadow has replayed every step the live filter made."""
        return not self.queue

    def advance(self, after_predict: Callable[[RollEstimator, float], None] | None = None
                ) -> bool:
        """Replay up to ``steps_per_update`` queued steps; returns :attr:`done`.

        ``after_predict(shadow, dt)`` runs after each replayed prediction (extra process noise).
        """
        shadow, queue = self.shadow, self.queue
        count = min(self.steps_per_update, len(queue))
        for _ in range(count):
            dt, speed, delta, z, std = queue.popleft()
            if shadow.predict(dt, speed, delta):
                if after_predict is not None:
                    after_predict(shadow, dt)
                shadow.update(z, std)
        self.replayed = count
        return self.done


class NoAdaptation:
    """Learning off: the configured vehicle throughout, no extra noise, nothing learned.

    ``reason`` says why (:data:`DISABLED` or :data:`NO_ROLL_GYRO`).
    """

    learner: Learner | None = None
    rebuild: Rebuild | None = None
    replayed = 0
    roll_moment_std = 0.0

    def __init__(self, reason: str = DISABLED) -> None:
        self.reason = reason

    def widen(self, est: RollEstimator, dt: float) -> None:
        """No roll-moment noise beyond the configured one."""

    def learn(self, step: Estimate, ltr: float, live: RollEstimator) -> Learned:
        """Return the configured vehicle's h_s, not estimated."""
        return Learned(live.vehicle.roll_moment_arm)

    def restart(self) -> None:
        """Nothing to restart."""

    def cancel(self) -> None:
        """Nothing to cancel."""

    def reconfigure(self, config: LoadEstimationConfig) -> None:
        """Ignored while learning is off."""


class Adaptation:
    """The learner, fed after each step, with the vehicle feedback and the filter rebuild.

    ``reconfigure(vehicle)`` swaps the pipeline's vehicle and returns the new live filter.
    :attr:`rebuild` is the rebuild in progress (None when there is none), :attr:`replayed`
    the recorded steps it replayed in the last step.
    """

    def __init__(self, learner: Learner, reconfigure: Reconfigure) -> None:
        self.learner = learner
        self._reconfigure = reconfigure
        self._history = FilterHistory(learner.config.max_rebuild_time)
        self.rebuild: Rebuild | None = None
        self.replayed = 0
        self._t = math.nan  # time of the last sample fed to the learner
        self._fed_back = math.nan  # time the vehicle was last fed back
        self._rejected = learner.rejected  # the learner's ``rejected`` at the last feedback

    @property
    def roll_moment_std(self) -> float:
        """Standard deviation [N m] of the learned roll moment."""
        return self.learner.roll_moment_std

    def widen(self, est: RollEstimator, dt: float) -> None:
        """Widen filter ``est`` for the uncertain roll moment over the last step ``dt`` [s].

        The learner's roll-moment standard deviation as white roll-moment noise of the same
        stationary roll variance (:func:`roll_predictor.estimator.roll_moment_noise_psd`); it
        acts only in turns (``a_y + g phi`` != 0), so straight driving is unchanged.
        """
        moment_std = self.learner.roll_moment_std
        if moment_std > 0.0:  # zero while the configured vehicle is kept
            est.add_roll_moment_noise(roll_moment_noise_psd(
                est.vehicle, moment_std, est.specific_force()), dt)

    def restart(self) -> None:
        """After a filter reset: the learner restarts, a rebuild in progress is dropped."""
        self.learner.restart()
        self.rebuild = None

    def cancel(self) -> None:
        """Drop the rebuild (built for the previous vehicle or filter configuration)."""
        self.rebuild = None

    def reconfigure(self, config: LoadEstimationConfig) -> None:
        """Apply the run-time fields of ``config``."""
        self.learner.config = config

    def learn(self, step: Estimate, ltr: float, live: RollEstimator) -> Learned:
        """Feed the learner after ``step`` (its LTR ``ltr``); feed the vehicle back.

        ``live`` is the pipeline's 3-DOF filter; the learner needs it active and the
        roll rate, lateral acceleration and yaw rate accepted.
        """
        learner, t = self.learner, step.t
        self.replayed = 0
        if not (step.active and live.active):  # learning needs the 3-DOF filter
            learner.restart()
            self._history.drop()
            self.rebuild = None
            self._t = math.nan
        else:
            self._history.record(step.record)
            self._advance_rebuild(step.record, live)
            if {"roll_rate", "lateral_accel", "yaw_rate"} <= set(step.accepted):
                z = step.record[3]
                if math.isfinite(self._t):
                    learner.update(t - self._t, z["roll_rate"], z["lateral_accel"],
                                   z["yaw_rate"], step.speed, ltr)
                self._t = t
            if self._may_checkpoint(step):
                self._history.checkpoint(live)
            self._feed_back(t, live)
        return Learned(learner.roll_moment_arm, learner.roll_moment_arm_std)

    def _may_checkpoint(self, step: Estimate) -> bool:
        """Whether this step's filter state may become the rebuild checkpoint.

        Only without lateral excitation (the model-dependent states are then close to straight
        ahead whatever the vehicle), and only once the learner is ``settled`` (its h_s or
        roll-gradient uncertainty within ``checkpoint_std``): until then the accelerometer bias
        the filter learns depends on a vehicle that may be wrong, so the checkpoint stays where
        it was, at the start of the drive, or, once that is older than ``max_rebuild_time``
        (dropped), the next unexcited step. Never during a rebuild: the live state then still
        carries what the old vehicle taught it.
        """
        learner = self.learner
        if self.rebuild is not None:  # the live state is not rebuilt yet
            return False
        if learner.excited or abs(step.ay) >= learner.config.min_lateral_excitation:
            return False
        return self._history.state is None or learner.settled

    def _feed_back(self, t: float, live: RollEstimator) -> None:
        """Every ``update_period`` [s] swap in the learned vehicle if it changed enough.

        At once when the data have just rejected the configured vehicle (the learner's
        ``rejected``): the filter is then known to run on a wrong roll gradient.
        """
        cfg = self.learner.config
        just_rejected = self.learner.rejected and not self._rejected
        self._rejected = self.learner.rejected
        if (math.isfinite(self._fed_back) and t - self._fed_back < cfg.update_period
                and not just_rejected):
            return
        self._fed_back = t
        vehicle = self.learner.vehicle()
        if relative_change(live.vehicle, vehicle) > cfg.min_relative_change:
            change = abs(roll_gradient(vehicle) / roll_gradient(live.vehicle) - 1.0)
            rebuilding = self.rebuild is not None
            live = self._reconfigure(vehicle)  # cancels a rebuild in progress
            if (change > cfg.rebuild_change or rebuilding) and self._history.state is not None:
                self.rebuild = Rebuild(live.twin(), self._history, cfg.rebuild_steps_per_update)

    def _advance_rebuild(self, record: Step, live: RollEstimator) -> None:
        """Give the live step to the rebuild in progress and replay a bounded share of it.

        At most ``rebuild_steps_per_update`` recorded steps per live step; once the shadow
        filter has caught up, its state and covariance replace the live filter's.
        """
        rebuild = self.rebuild
        if rebuild is None:
            return
        rebuild.push(record)
        rebuild.steps_per_update = self.learner.config.rebuild_steps_per_update
        done = rebuild.advance(self.widen)
        self.replayed = rebuild.replayed
        if done:
            live.take_over(rebuild.shadow)
            self.rebuild = None


def learning_runs(config: LoadEstimationConfig, estimator: EstimatorConfig) -> bool:
    """Whether ``config`` learns with the filter's IMU: enabled, and the roll-rate gyro used.

    The roll equation the learner fits needs the roll rate of the sprung mass;
    ``imu.use_roll_rate`` true implies a mounting that has it (``EstimatorConfig`` checks).
    """
    return config.enabled and estimator.use_roll_rate


def make_adaptation(config: LoadEstimationConfig, vehicle: VehicleParams,
                    estimator: EstimatorConfig, reconfigure: Reconfigure
                    ) -> Adaptation | NoAdaptation:
    """Make the configured learner's :class:`Adaptation`; :class:`NoAdaptation` when off."""
    if not learning_runs(config, estimator):
        return NoAdaptation(NO_ROLL_GYRO if config.enabled else DISABLED)
    return Adaptation(make_learner(config, vehicle, estimator.mounting), reconfigure)
