"""Horizon prediction of the 3-DOF model: LTR, time to rollover and exceedance probability.

From the filter's estimate ``x0 = [beta, r, phi_dot, phi, d_F, d_M]`` with covariance ``P0``
(6x6; a 4-state estimate is taken with zero tyre-force disturbance), the linear model with the
filter's tyre-force disturbance states (:func:`roll_predictor.estimator.dynamic_model`),
discretised over ``step`` [s], is propagated over ``horizon`` [s]::

    x_k = F^k x0 + sum_{j<k} F^(k-1-j) G u_j,        P_k = F^k P0 F^k' + Q_k,
    Q_0 = 0,  Q_k+1 = F Q_k F' + Q

The disturbances carry what the linear tyres get wrong right now (friction saturation, load
sensitivity); the current LTR (``ltr_now``) always includes them. Along the horizon
``disturbance = 'decay'`` (default) relaxes them towards zero with the filter's time constant,
so the prediction starts from the tyre forces the truck has now and settles where the friction
model below puts it; ``'hold'`` keeps them constant (trusts the current deficit to persist);
``'ignore'`` drops them (pure linear tyres from the current model state).

The steering ``u_j`` over step ``j`` is given by the steering assumption:

``hold``
    the current road-wheel angle held (the time-to-rollover convention of Chen & Peng);
``extrapolate``
    the measured steering rate decaying to zero with time constant ``tau``:
    ``delta(t) = delta0 + rate tau (1 - exp(-t/tau))``; step ``j`` uses the mean of its end
    values.

Per speed bin the powers ``F^k``, the input responses ``F^(k-1-j) G`` and ``Q_k`` are
projected once on the outputs (LTR, roll angle, ``a_y + g phi``) and only the projections kept,
so one linear prediction is a handful of small matrix products (no Python loop over the
horizon). The LTR (:mod:`roll_predictor.load_transfer`) along the horizon is Gaussian with mean
``row . x_k + feed delta(t_k)`` and variance ``row P_k row'``; the process noise is the filter's
noise model (:class:`roll_predictor.estimator.FilterNoise`), so the spread grows with the
horizon as the filter's own one-step uncertainty would. With online load estimation the
uncertain roll moment ``m_s h_s`` adds the filter's extra roll-moment noise at the predicted
``a_y + g phi`` of every step (``moment_std`` of :meth:`Predictor.predict`).

Friction limit: linear tyres keep building lateral force with steer while a real truck's
tyres saturate (and cannot exceed ``|a_y| = mu g``), which makes the held-steer prediction
pessimistic (MODEL.md).

``friction = 'anchored'`` (default)
    the single-track-with-roll model is integrated along the horizon with nonlinear axle
    forces: each axle's brush characteristic is learned from the filter's current tyre-force
    disturbances (:mod:`roll_predictor.axle_tyres`), so it passes through the force the truck
    has now and saturates with this truck's grip as the slip grows. The linear part is
    propagated exactly (the step matrices above, disturbances held over a step) and the axle
    forces' departure from the linear tyres enters as the disturbances ``d_F, d_M`` at every
    step (exponential Euler), so the LTR along the horizon is the same output as now. The
    model residual (``residual``: what moves the filter's estimate that the model does not
    explain, :mod:`roll_predictor.horizon_anchor`) is a forcing of the model states that
    belongs to the turn the truck is in: along the horizon it acts with the share
    ``clip((e_k e_0 + E0²) / (e_0² + E0²), 0, 1)`` of the horizon's own lateral specific force
    ``e_k = a_y + g phi`` against the current one ``e_0`` (``E0`` =
    :data:`roll_predictor.horizon_anchor.RESIDUAL_FORCE_FLOOR`). In a steady turn the share is
    1 and the current state is a fixed point of this horizon (the prediction stays where the
    truck is); where the horizon unwinds the turn the share fades with it, and where the held
    steer turns the truck the other way (a counter-steer) the residual of the present turn
    does not act against the new one. Near straight driving (``|e_0|`` well below ``E0``:
    a road bank) it is held. The spread along the horizon is the linear one
    (``disturbance`` ignored: the disturbances are the axle model's).
``friction = 'brush'``
    the steering along the horizon is replaced by its *equivalent* angle: the one whose linear
    steady state is the steady turn of the same truck on brush tyres of friction ``mu``
    (:mod:`roll_predictor.steady_cornering`), so the linear transient settles where saturating
    tyres of the configured friction would;
``friction = 'none'``
    the plain linear prediction.

Time to rollover is the first time the predicted mean ``|LTR|`` (or ``|phi|`` with
``limit = 'roll'``) reaches the limit, linearly interpolated between steps, ``None`` when it does
not within the horizon; 0 when the limit is already reached now. The exceedance probability is
``max_k P(|y_k| >= limit)`` over the per-step Gaussians (restricted to the steps up to a time
ahead by :meth:`Prediction.probability_within`, for warnings that must mean "soon"): a lower
bound of the first-passage
probability ``P(any k: |y_k| >= limit)`` that is tight when successive steps are strongly
correlated, as they are here (smooth, low-noise trajectories); the union (Boole) upper bound
``sum_k P_k`` would count one excursion once per step and is far too loose to threshold.
"""

from __future__ import annotations

import contextlib
import math
from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from scipy.linalg import expm
from scipy.special import ndtr

from ..estimation.estimator import (
    N_DYNAMIC,
    FilterNoise,
    dynamic_model,
    roll_forcing,
    roll_moment_noise_psd,
)
from ..kernels import compiler
from ..kernels import horizon as horizon_kernels
from ..model.discrete import DiscreteModel, DiscreteModelCache, van_loan
from ..model.load_transfer import LinearOutput, ltr_output, roll_output
from ..model.steady_cornering import CorneringTable, cornering_table, equivalent_steer
from ..model.vehicle import GRAVITY, VehicleParams
from ..model.yaw_roll import PHI, ay_row
from ..ranges import check_settings, setting
from .anchor import RESIDUAL_FORCE_FLOOR
from .axle_tyres import Axle, AxleSplit

STEERING_ASSUMPTIONS: tuple[str, ...] = ("hold", "extrapolate")
LIMITS: tuple[str, ...] = ("ltr", "roll")
FRICTION_MODELS: tuple[str, ...] = ("none", "brush", "anchored")
DISTURBANCES: tuple[str, ...] = ("hold", "decay", "ignore")
MAX_STEPS = 2000
_NO_RESIDUAL = np.zeros(4)
_NO_PSD = np.zeros(0)


@dataclass(frozen=True)
class PredictionConfig:
    """Configuration of :class:`Predictor` (parameters ``prediction.*``)."""

    PREFIX = "prediction"

    horizon: float = setting("prediction horizon", "s", 0.05, 60.0, default=3.0)
    step: float = setting(
        "propagation step; horizon / step is rounded to a whole number of steps", "s", 0.001, 1.0,
        default=0.05)
    steering: str = setting(
        "'hold' or 'extrapolate' (see the module docstring)", choices=STEERING_ASSUMPTIONS,
        default="hold")
    steer_rate_time_constant: float = setting(
        "decay time constant of the extrapolated steering rate", "s", 0.01, 10.0, default=0.3)
    limit: str = setting(
        "'ltr' (|LTR| >= ltr_limit) or 'roll' (|phi| >= roll_limit, for users without track "
        "geometry)", choices=LIMITS, default="ltr")
    ltr_limit: float = setting(
        "LTR limit of the time to rollover (1 = wheel lift)", "", 0.05, 2.0, default=0.9)
    roll_limit: float = setting(
        "roll-angle limit of the 'roll' alternative", "rad", 0.001, 1.0, default=math.radians(6.0))
    friction: str = setting(
        "'anchored' (nonlinear axle forces learned from the filter's tyre-force disturbances), "
        "'brush' (steer replaced by its brush-tyre equivalent) or 'none' (plain linear "
        "prediction); see the module docstring", choices=FRICTION_MODELS, default="anchored")
    mu: float = setting(
        "tyre-road friction coefficient of the friction limit (for 'anchored', the prior of "
        "the learned axle grip)", "", 0.05, 2.0, default=0.9)
    mu_spread: float = setting(
        "log standard deviation of that prior ('anchored'): how far the truck's axle grip may "
        "be from mu times the axle load before the filter's tyre forces say so", "", 0.01, 3.0,
        default=0.3)
    residual_time_constant: float = setting(
        "low-pass time constant of the model residual and the learned axle characteristics of "
        "an 'anchored' horizon (roll_predictor.horizon_anchor)", "s", 0.01, 60.0, default=0.5)
    load_degression: float = setting(
        "k2 of the tyres' load-degressive stiffness K(F_z) = K x (1 - k2 (x - 1)), x = F_z / "
        "F_z0, along an 'anchored' horizon (roll_predictor.axle_tyres): how much axle "
        "stiffness the load transfer costs (typical truck tyres 0.1-0.3)", "", 0.0, 0.5,
        default=0.2)
    disturbance: str = setting(
        "'hold', 'decay' or 'ignore': the tyre-force disturbance states along the horizon (see "
        "the module docstring)", choices=DISTURBANCES, default="decay")
    speed_resolution: float = setting(
        "speed bin of the precomputed horizon matrices", "m/s", 0.001, 5.0, default=0.25)
    min_speed: float = setting(
        "below this speed the 1/V model is not valid (no prediction)", "m/s", 0.5, 50.0,
        default=3.0)
    period: float = setting(
        "the horizon is recomputed at most this often of message time (0: every filter step); "
        "between, the pipeline reuses it with the current LTR and the times shifted, so a 1 kHz "
        "IMU does not pay for 1000 horizons a second", "s", 0.0, 1.0, default=0.02)

    def __post_init__(self) -> None:
        """Validate every field; ``ValueError`` names the field and its allowed range."""
        check_settings(self)
        if self.step > self.horizon:
            raise ValueError(f"prediction.step = {self.step} s must not exceed "
                             f"prediction.horizon = {self.horizon} s")
        if self.n_steps > MAX_STEPS:
            raise ValueError(f"prediction.horizon / prediction.step = {self.n_steps} steps "
                             f"exceeds {MAX_STEPS}; use a longer step")

    @property
    def n_steps(self) -> int:
        """Number of propagation steps in the horizon."""
        return max(1, round(self.horizon / self.step))


@dataclass(frozen=True)
class Prediction:
    """Result of one horizon prediction (times in seconds from the estimate's time).

    Attributes:
        ltr_now: LTR of the current estimate, tyre-force disturbances included (> 0 in a left
            turn).
        ltr_now_std: its standard deviation.
        ltr_peak: signed predicted LTR at the peak of the predicted mean |LTR|.
        t_peak: time of that peak [s].
        time_to_rollover: first time [s] the predicted mean of the limited quantity (|LTR| or
            |phi|, see ``limit``) reaches its limit, ``None`` if not within the horizon.
        exceedance_probability: ``max_k P(|y_k| >= limit)``, in [0, 1].
        limit: ``'ltr'`` or ``'roll'``: which quantity the two fields above refer to.
        t: (N+1,) horizon times [s], ``t[0] = 0``.
        ltr_mean: (N+1,) predicted LTR mean.
        ltr_std: (N+1,) predicted LTR standard deviation.
        roll_mean: (N+1,) predicted roll angle phi [rad].
        roll_std: (N+1,) its standard deviation [rad].
        steer: (N+1,) road-wheel angle [rad] assumed at ``t`` (after the friction cap).
        step_probability: (N+1,) ``P(|y_k| >= limit)`` at each horizon time (None: not
            known, the exceedance probability stands for every time ahead).
        elapsed: time [s] since the horizon was computed (``t`` is from then).
    """

    ltr_now: float
    ltr_now_std: float
    ltr_peak: float
    t_peak: float
    time_to_rollover: float | None
    exceedance_probability: float
    limit: str
    t: np.ndarray
    ltr_mean: np.ndarray
    ltr_std: np.ndarray
    roll_mean: np.ndarray
    roll_std: np.ndarray
    steer: np.ndarray
    step_probability: np.ndarray | None = None
    elapsed: float = 0.0

    def aged(self, elapsed: float, ltr_now: float, ltr_now_std: float) -> "Prediction":
        """Return this prediction ``elapsed`` [s] later with the current LTR (times shifted)."""
        ttr = self.time_to_rollover
        return replace(self, ltr_now=ltr_now, ltr_now_std=ltr_now_std,
                       t_peak=max(0.0, self.t_peak - elapsed),
                       time_to_rollover=None if ttr is None else max(0.0, ttr - elapsed),
                       elapsed=self.elapsed + elapsed)

    def probability_within(self, ahead: float) -> float:
        """``max P(|y_k| >= limit)`` over the horizon steps from now to ``ahead`` [s] from now.

        The exceedance probability restricted to "soon" (the critical warning's question);
        the step at or just past ``ahead`` is included, so a crossing exactly then counts.
        """
        if self.step_probability is None:
            return self.exceedance_probability
        lo = int(np.searchsorted(self.t, self.elapsed, side="right")) - 1
        hi = int(np.searchsorted(self.t, self.elapsed + ahead, side="left"))
        return float(self.step_probability[max(lo, 0):hi + 1].max())

    def ltr_at(self, ahead: float) -> float:
        """Predicted mean LTR ``ahead`` [s] from now (linear interpolation on the horizon)."""
        return float(np.interp(ahead, self.t, self.ltr_mean))


@dataclass(frozen=True)
class HorizonModel:
    """Precomputed horizon matrices at one speed (bin centre ``speed`` [m/s]).

    Attributes:
        step: the discrete model over one step.
        ltr: LTR output at this speed.
        cornering: steady turn on brush tyres (the friction limit) at this speed.
        along: the LTR and the roll angle, in this order, projected on the horizon (what
            :meth:`Predictor.predict` needs, without propagating the full state covariance).
        force_along: the same for ``a_y + g phi`` [m/s²], what the roll moment ``m_s h_s``
            acts on (for the uncertainty of the roll moment arm).
        rows: ``F[:4, :6]`` and ``G[:4]`` of a *double* step, then the LTR row, flat (34,),
            with the disturbance columns ``d_F, d_M`` turned into the front and rear
            axle force columns (``d_F = dF_f + dF_r``, ``d_M = l_f dF_f - l_r dF_r``): the
            nonlinear horizon's loop runs at twice the step and interpolates between.
        forcing: (4, 4) ``int_0^(2 step) e^(A s) ds`` of the model states: a double step's
            response to a constant forcing of their derivatives (the model residual).
        specific_force: the lateral specific force ``a_y + g phi`` [m/s²] as a row over
            ``beta, r, phi_dot, phi``, the front and rear axle force and the steer (what the
            model residual's share along the loop is computed from).
    """

    step: DiscreteModel
    ltr: LinearOutput
    cornering: CorneringTable
    along: "OutputAlong"
    force_along: "OutputAlong"
    rows: np.ndarray
    forcing: np.ndarray
    specific_force: np.ndarray


@dataclass(frozen=True)
class OutputAlong:
    """``m`` linear outputs ``y = row . x + feed delta`` projected on the horizon steps.

    For each output, ``y_k = gains[k] . x0 + inputs[k] . u + feed delta_k`` and
    ``var(y_k) = gains[k] P0 gains[k]' + noise[k]``, plus, for extra white roll-moment noise
    of PSD ``q_j`` over step ``j``, ``sum_{j<k} q_j moment[k-1-j]``. Stacked, so that one
    prediction projects all its outputs in one product.

    Attributes:
        gains: (m, N+1, n) ``row F^k``.
        inputs: (m, N+1, N) ``row F^(k-1-j) G``.
        noise: (m, N+1) ``row Q_k row'``.
        feed: (m, 1) steer feed-through of the outputs.
        moment: (m, N) ``row F^i Q1 F^i' row'``, ``Q1`` the noise of one step of unit
            roll-moment PSD [1/(N m)² s]: the output variance ``i + 1`` steps after such a step.
    """

    gains: np.ndarray
    inputs: np.ndarray
    noise: np.ndarray
    feed: float
    moment: np.ndarray

    @classmethod
    def project(cls, outputs: Sequence[LinearOutput], powers: np.ndarray,
                responses: np.ndarray, noise: np.ndarray, moment_noise: np.ndarray
                ) -> "OutputAlong":
        """Project ``outputs`` on stacked ``F^k``, responses, ``Q_k`` and the unit ``Q1``."""
        rows = np.array([output.row for output in outputs])
        gains = np.einsum("mi,kij->mkj", rows, powers)
        return cls(gains, np.einsum("mi,kij->mkj", rows, responses),
                   np.einsum("mi,kij,mj->mk", rows, noise, rows),
                   np.array([[output.feed] for output in outputs]),
                   np.einsum("mki,ij,mkj->mk", gains[:, :-1], moment_noise, gains[:, :-1]))

    def mean(self, x0: np.ndarray, inputs: np.ndarray, steer: np.ndarray) -> np.ndarray:
        """(m, N+1) means of the outputs at every horizon step."""
        return self.gains @ x0 + self.inputs @ inputs + self.feed * steer

    def along(self, x0: np.ndarray, p0: np.ndarray, inputs: np.ndarray, steer: np.ndarray,
              moment_psd: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(m, N+1) means and standard deviations of the outputs at every horizon step.

        ``moment_psd`` (N,): extra white roll-moment PSD [(N m)² s] held over each step.
        """
        return self.mean(x0, inputs, steer), self.spread(p0, moment_psd)

    def spread(self, p0: np.ndarray, moment_psd: np.ndarray | None = None) -> np.ndarray:
        """(m, N+1) standard deviations of the outputs (``moment_psd`` as in :meth:`along`)."""
        return horizon_kernels.spread(self.gains, np.ascontiguousarray(p0, dtype=float),
                                      self.noise, self.moment,
                                      _NO_PSD if moment_psd is None else moment_psd)


def build_horizon_model(step: DiscreteModel, n_steps: int, ltr: LinearOutput,
                        cornering: CorneringTable, arms: tuple[float, float],
                        forcing: np.ndarray | None = None) -> HorizonModel:
    """Project ``F^k``, ``F^(k-1-j) G`` and ``Q_k`` (``k = 0..n_steps``) on the outputs.

    ``arms``: ``(l_f, l_r)`` [m], the CG to axle distances (the loop's axle force columns).
    ``forcing`` (4,): response of the model state to a unit roll moment
    (:func:`roll_predictor.estimator.roll_forcing`), for the extra roll-moment noise of an
    uncertain roll moment arm (none: that noise is not available). The stacked matrices are
    only needed here, once per speed bin: the model keeps their projections.
    """
    f, g, q = step.F, step.G, step.Q
    n = f.shape[0]
    powers = np.empty((n_steps + 1, n, n))
    noise = np.empty((n_steps + 1, n, n))
    powers[0], noise[0] = np.eye(n), 0.0
    for k in range(n_steps):  # once per speed bin, not per prediction
        powers[k + 1] = f @ powers[k]
        noise[k + 1] = f @ noise[k] @ f.T + q
    impulse = powers[:n_steps] @ g  # (N, 4): F^i G
    responses = np.zeros((n_steps + 1, n, n_steps))
    for k in range(1, n_steps + 1):
        responses[k, :, :k] = impulse[k - 1::-1].T
    noise = 0.5 * (noise + noise.transpose(0, 2, 1))
    unit = np.zeros((n, n))
    if forcing is not None:
        g = np.zeros(n)
        g[:4] = forcing
        unit = van_loan(step.A, np.outer(g, g), step.dt)
    ay, ay_feed = ay_row(step.A, step.B, step.speed)
    ay[PHI] += GRAVITY
    force = LinearOutput(row=ay, feed=ay_feed)
    f2 = f @ f  # the nonlinear horizon's loop steps twice the step (its cost, ~halved)
    lf, lr = arms
    axle_columns = np.array([[1.0, 1.0], [lf, -lr]])  # (d_F, d_M) per (dF_f, dF_r)
    to_axles = np.zeros((N_DYNAMIC, 6))
    to_axles[:4, :4] = np.eye(4)
    to_axles[4:, 4:] = axle_columns
    loop = np.concatenate([(f2[:4, :N_DYNAMIC] @ to_axles).ravel(), (f @ step.G + step.G)[:4],
                           ltr.row[:N_DYNAMIC] @ to_axles])
    specific = np.append(force.row[:N_DYNAMIC] @ to_axles, force.feed)
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n], block[:n, n:] = step.A, np.eye(n)
    forcing_step = expm(block * 2.0 * step.dt)[:4, n:n + 4]
    return HorizonModel(step, ltr, cornering,
                        OutputAlong.project((ltr, roll_output(n)), powers, responses, noise, unit),
                        OutputAlong.project((force,), powers, responses, noise, unit),
                        np.ascontiguousarray(loop), forcing_step, np.ascontiguousarray(specific))


class Predictor:
    """Horizon prediction, LTR, time to rollover and exceedance probability.

    Args:
        vehicle: the vehicle parameters (track width and roll-centre height for the LTR).
        config: the prediction configuration.
        noise: process noise model along the horizon (the filter's by default).
        max_entries: speed bins kept in the least-recently-used cache of horizon matrices.
    """

    def __init__(self, vehicle: VehicleParams, config: PredictionConfig = PredictionConfig(),
                 noise: FilterNoise | None = None, max_entries: int = 256) -> None:
        self.vehicle = vehicle
        self.config = config
        self.noise = noise or FilterNoise()
        self.max_entries = int(max_entries)
        self._steps = DiscreteModelCache(self._continuous, min_speed=config.min_speed,
                                         speed_resolution=config.speed_resolution,
                                         max_entries=max_entries)
        self._models: OrderedDict[float, HorizonModel] = OrderedDict()
        self._last: tuple[float, HorizonModel] | None = None  # (speed asked, its model)
        self._anchored = config.friction == "anchored"
        self.axles = AxleSplit(vehicle, config.mu, config.mu_spread, config.load_degression)
        n = config.n_steps
        self.t = np.arange(n + 1) * config.step
        compiler.warm_up()  # once per process, before the first sample

    def _continuous(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # 'ignore' starts them at zero and holds them there: the plain linear model. 'decay'
        # relaxes the current deficit with the filter's time constant (not driven further: the
        # steady state is the friction model's job).
        # 'anchored' holds them over each step: they are the axle model's, set every step.
        decay = self.config.disturbance == "decay" and not self._anchored
        mode = "decay" if decay else "hold"
        return dynamic_model(self.vehicle, speed, self.noise, mode, driven=False)

    def horizon_model(self, speed: float) -> HorizonModel:
        """Precomputed horizon matrices for ``speed`` [m/s] (cached per speed bin).

        Raises :class:`roll_predictor.discrete.LowSpeedError` below ``min_speed``. The model
        of the last speed asked for is kept aside: a pipeline step asks twice (current LTR and
        horizon) at the same speed.
        """
        if self._last is not None and self._last[0] == speed:
            return self._last[1]
        model = self._binned_model(speed)
        self._last = (speed, model)
        return model

    def _binned_model(self, speed: float) -> HorizonModel:
        step = self._steps.get(speed, self.config.step)
        model = self._models.get(step.speed)
        if model is not None:
            self._models.move_to_end(step.speed)
            return model
        model = build_horizon_model(step, self.config.n_steps,
                                    ltr_output(self.vehicle, step.A, step.B, step.speed),
                                    cornering_table(self.vehicle, step.speed, self.config.mu),
                                    (self.axles.lf, self.axles.lr),
                                    roll_forcing(self.vehicle, step.speed))
        self._models[step.speed] = model
        if len(self._models) > self.max_entries:
            self._models.popitem(last=False)
        return model

    def steering_profile(self, delta: float, delta_rate: float = 0.0) -> np.ndarray:
        """Road-wheel angle [rad] assumed at the horizon times ``t`` (before the friction cap)."""
        cfg = self.config
        if cfg.steering == "hold" or delta_rate == 0.0:
            return np.full(self.t.shape, float(delta))
        tau = cfg.steer_rate_time_constant
        return delta + delta_rate * tau * -np.expm1(-self.t / tau)

    def _inputs(self, model: HorizonModel, delta: float, delta_rate: float
                ) -> tuple[np.ndarray, np.ndarray]:
        """Assumed steer at the horizon times and held over each step (friction applied)."""
        steer = self._effective(self.steering_profile(delta, delta_rate), model)
        return steer, 0.5 * (steer[:-1] + steer[1:])

    @property
    def _with_disturbances(self) -> bool:
        return self._anchored or self.config.disturbance != "ignore"

    def _anchored_outputs(self, model: HorizonModel, x0: np.ndarray, p0: np.ndarray,
                          steer: np.ndarray, inputs: np.ndarray, residual: np.ndarray | None,
                          axles: tuple[Axle, Axle] | None) -> tuple[np.ndarray, np.ndarray]:
        """(N+1,) LTR and roll angle [rad] along the horizon with the learned axle forces.

        ``x_k+2 = F^2 x_k + (F + I) G u`` with ``d_F, d_M`` of ``x_k`` set from the axle
        characteristics (see the module docstring) and held over the double step, ``u`` the
        mean input of the two steps, plus the model residual with its share at ``x_k`` (module
        docstring) over the double step; the states in between are interpolated linearly (the
        LTR's state part with them, its steer feed-through at every step).
        """
        ltr_feed = model.ltr.feed
        ltr = float(model.ltr.row @ x0 + ltr_feed * steer[0])
        front, rear = axles or self.axles.learn(x0, p0, model.step.speed, float(steer[0]), ltr)
        ax, speed = self.axles, model.step.speed
        tyres = np.array([ax.kf, ax.kr, ax.k2, ax.lf / speed, ax.lr / speed, ax.ef, ax.er,
                          ax.pitch_f * speed, ax.pitch_r * speed,  # per r * beta
                          0.5 * front.scale * front.grip, ax.kf / (3.0 * front.grip),
                          front.offset, 0.5 * rear.scale * rear.grip, ax.kr / (3.0 * rear.grip),
                          rear.offset])
        forced = _NO_RESIDUAL if residual is None else (
            model.forcing @ np.asarray(residual, dtype=float)[:4])
        native = compiler.native
        states, rolls = horizon_kernels.anchored_loop(
            native(model.rows), native(tyres), native(np.ascontiguousarray(x0, dtype=float)),
            native(steer), native(inputs), native(forced), native(model.specific_force),
            RESIDUAL_FORCE_FLOOR * RESIDUAL_FORCE_FLOOR, ltr, ltr_feed)
        return states + ltr_feed * steer, rolls

    def _effective(self, steer: np.ndarray, model: HorizonModel) -> np.ndarray:
        if self.config.friction in ("none", "anchored"):
            return steer
        return equivalent_steer(model.cornering, steer)

    def ltr_now(self, x: np.ndarray, P: np.ndarray, speed: float, delta: float
                ) -> tuple[float, float]:
        """Return the current LTR and its standard deviation (tyre-force disturbances in)."""
        return self.horizon_model(speed).ltr.value_and_std(*_dynamic(x, P, True), delta)

    def predict(self, x: np.ndarray, P: np.ndarray, speed: float, delta: float,
                delta_rate: float = 0.0, moment_std: float = 0.0,
                now: tuple[float, float] | None = None,
                residual: np.ndarray | None = None,
                axles: tuple[Axle, Axle] | None = None) -> Prediction:
        """Predict LTR, time to rollover and exceedance probability (module docstring).

        ``x``: state ``[beta, r, phi_dot, phi]``, optionally followed by the filter's
        disturbances ``d_F, d_M`` (further bias entries are ignored); ``P`` its covariance (the
        matching leading block is used); ``speed`` [m/s] held over the horizon; ``delta`` the
        current road-wheel angle [rad] (> 0 left) and ``delta_rate`` [rad/s] its rate (used by
        ``'extrapolate'``).

        ``moment_std`` [kg m]: standard deviation of the roll moment ``m_s h_s`` (online load
        estimation); it adds the white roll-moment noise of the filter
        (:func:`roll_predictor.estimator.roll_moment_noise_psd`) at the predicted
        ``a_y + g phi`` of every step, so the LTR and roll spread, and with them the
        exceedance probability, grow with the uncertainty of the load. 0: none.
        ``now`` is :meth:`ltr_now` of the same arguments when the caller has it already;
        ``residual``: (4,) the model residual of an ``'anchored'`` horizon, as the truck has it
        now (:mod:`roll_predictor.horizon_anchor`; None: zero); ``axles``: front and rear axle
        characteristics of an ``'anchored'`` horizon (None: learned from ``x``, ``P`` alone).
        """
        model = self.horizon_model(speed)
        x0, p0 = _dynamic(x, P, self._with_disturbances)
        steer, inputs = self._inputs(model, delta, delta_rate)
        psd = self._moment_psd(model, x0, inputs, steer, moment_std)
        if self._anchored:
            ltr_std, roll_std = model.along.spread(p0, psd)
            ltr_mean, roll_mean = self._anchored_outputs(model, x0, p0, steer, inputs, residual,
                                                         axles)
        else:
            (ltr_mean, roll_mean), (ltr_std, roll_std) = model.along.along(x0, p0, inputs,
                                                                            steer, psd)
        if self.config.limit == "ltr":
            risk_mean, risk_std, limit = ltr_mean, ltr_std, self.config.ltr_limit
        else:
            risk_mean, risk_std, limit = roll_mean, roll_std, self.config.roll_limit
        peak = int(np.argmax(np.abs(ltr_mean)))
        now, now_std = now or self.ltr_now(x, P, speed, delta)
        step_probability = exceedance_steps(risk_mean, risk_std, limit)
        return Prediction(
            ltr_now=now, ltr_now_std=now_std,
            ltr_peak=float(ltr_mean[peak]), t_peak=float(self.t[peak]),
            time_to_rollover=first_crossing(self.t, np.abs(risk_mean), limit),
            exceedance_probability=float(step_probability.max()),
            limit=self.config.limit, t=self.t, ltr_mean=ltr_mean, ltr_std=ltr_std,
            roll_mean=roll_mean, roll_std=roll_std, steer=steer,
            step_probability=step_probability)


    def _moment_psd(self, model: HorizonModel, x0: np.ndarray, inputs: np.ndarray,
                    steer: np.ndarray, moment_std: float) -> np.ndarray | None:
        """Extra roll-moment PSD [(N m)² s] per step for ``moment_std`` [kg m] (None if 0)."""
        if not moment_std > 0.0:
            return None
        force = model.force_along.mean(x0, inputs, steer)[0]
        # the mean square of a_y + g phi over each step (its two ends)
        square = 0.5 * (force[:-1] ** 2 + force[1:] ** 2)
        return roll_moment_noise_psd(self.vehicle, moment_std, 1.0) * square


def _dynamic(x: np.ndarray, P: np.ndarray, disturbances: bool) -> tuple[np.ndarray, np.ndarray]:
    """Leading ``[beta, r, phi_dot, phi, d_F, d_M]`` block, zero-padded, disturbances optional."""
    x = np.asarray(x, dtype=float)
    P = np.asarray(P, dtype=float)
    if disturbances and len(x) == N_DYNAMIC:
        return x, P  # already that block (read, never written)
    m = min(len(x), N_DYNAMIC if disturbances else 4)
    x0 = np.zeros(N_DYNAMIC)
    p0 = np.zeros((N_DYNAMIC, N_DYNAMIC))
    x0[:m] = x[:m]
    p0[:m, :m] = P[:m, :m]
    return x0, p0


def first_crossing(t: np.ndarray, magnitude: np.ndarray, limit: float) -> float | None:
    """First time ``magnitude`` reaches ``limit`` (linear interpolation), None if never."""
    above = np.flatnonzero(magnitude >= limit)
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0:
        return 0.0
    m0, m1 = magnitude[k - 1], magnitude[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (limit - m0) / (m1 - m0))


def exceedance_probability(mean: np.ndarray, std: np.ndarray, limit: float) -> float:
    """``max_k P(|y_k| >= limit)`` for Gaussian ``y_k ~ N(mean_k, std_k²)``.

    A zero standard deviation gives 0 or 1 (the mean's side of the limit).
    """
    return float(exceedance_steps(mean, std, limit).max())


def exceedance_steps(mean: np.ndarray, std: np.ndarray, limit: float) -> np.ndarray:
    """``P(|y_k| >= limit)`` per step for Gaussian ``y_k ~ N(mean_k, std_k²)``, in [0, 1]."""
    mean = np.asarray(mean, dtype=float)
    std = np.asarray(std, dtype=float)
    spread = std.min() > 0.0  # the usual case: no zero divisions, no mask
    with contextlib.nullcontext() if spread else np.errstate(divide="ignore", invalid="ignore"):
        prob = ndtr((mean - limit) / std) + ndtr((-limit - mean) / std)
    if not spread:
        prob = np.where(std > 0.0, prob, (np.abs(mean) >= limit).astype(float))
    return np.clip(prob, 0.0, 1.0)
