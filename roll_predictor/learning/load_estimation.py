"""Online learning of the load: roll moment ``m_s h_s``, load fraction and roll moment arm.

What is identifiable. The roll equation of the 3-DOF model (MODEL.md), written with what a
body-fixed IMU measures (``acc_y = a_y cos(phi) + g sin(phi) - h_imu phi''`` + bias, gyro_x =
``phi'`` + bias), is::

    (I_phi - m_s h_s h_imu) phi'' + C_phi phi' + K_phi phi = m_s h_s acc_y

It identifies the roll moment ``theta = m_s h_s`` [kg m] (and, weakly, I_phi), not h_s alone:
the two presets differ in mass, inertias, axle distances and cornering stiffnesses too. So the
estimate is mapped through a **load model**: a payload fraction ``lambda`` interpolates between
two load cases (default ``paper_unloaded`` at 0 and ``paper_loaded`` at 1). Every vehicle field
is linear in ``lambda`` except the two that follow from first moments (a payload of fixed
position adds mass and moment linearly): ``m_s h_s`` and ``m l_f`` are linear, so
``h_s = (m_s h_s)(lambda) / m_s(lambda)``, ``l_f = (m l_f)(lambda) / m(lambda)`` and
``l_r = L(lambda) - l_f``. Then ``theta`` is linear in ``lambda`` and ``I_phi``, ``K_phi``,
``C_phi`` are affine in ``theta``, so the roll equation stays *linear in theta*.

Signals. Both sides are filtered by the same band-pass ``G(s) = w_l^2 s^2 / ((s + w_h)^2
(s + w_l)^2)`` (a state-variable filter, exact ZOH per step): the ``s^2`` removes gyro and
accelerometer biases and a constant road bank, the low-pass the sensor noise, and the pass-band
gain is one, so ``a_bp`` is the band-passed lateral specific force [m/s²] and ``phi_bp``,
``phi_dot_bp``, ``phi_ddot_bp`` the band-passed roll angle, rate and acceleration, all from the
roll-rate gyro alone (the main filter's model-dependent roll estimate is not used)::

    y = K0 phi_bp + C0 phi_dot_bp + I0 phi_ddot_bp
      = theta (a_bp - K1 phi_bp - C1 phi_dot_bp - (I1 - h_imu) phi_ddot_bp) = theta x

with ``K(theta) = K0 + K1 theta`` etc. from the load model (``+ g phi_bp`` in ``x`` for a
gravity-compensated IMU).

Methods (``load_estimation.method``):

``rls``
    scalar recursive least squares on ``y = theta x`` every ``sample_period`` with exponential
    forgetting (time constant ``forgetting_time``) and equation-error variance
    ``equation_noise_std**2``.
``ekf``
    an output-error extended Kalman filter on the raw roll rate: states ``[phi, phi_dot,
    theta, b_gx]`` driven by the measured lateral specific force, theta a random walk
    (``random_walk`` in load fraction per sqrt(s)).

Excitation gating (both methods): the parameter and its variance are frozen (no update, no
forgetting, no random walk) unless the exponentially weighted RMS (time constant
``excitation_window``) of the band-passed kinematic lateral acceleration ``V r`` (speed times
the yaw gyro) exceeds ``min_lateral_excitation`` and that of ``phi_dot_bp`` exceeds
``min_roll_rate_excitation``. The gate takes ``V r``, not the specific force ``acc_y``: a road
bank entered on a straight changes ``acc_y`` by ``g sin(bank)`` and rolls the body with it,
which the regression would read as a suspension that rolls without lateral acceleration (a
soft one), while ``V r`` stays zero; also below ``min_speed`` and when the
filter's ``|LTR|`` exceeds ``max_ltr`` (near wheel lift the roll equation no longer holds). The
estimate is clipped to ``[min_roll_moment_arm, max_roll_moment_arm]``.

No rclpy here; :class:`roll_predictor.adaptation.Adaptation` feeds it and swaps the vehicle.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from scipy.linalg import expm

from ..estimation.measurement import ImuMounting, Mounting
from ..model.vehicle import FIELD_NAMES, GRAVITY, PRESETS, VehicleParams
from ..ranges import check_settings, setting

METHODS: tuple[str, ...] = ("rls", "ekf")
#: What is learned (``load_estimation.model``): the configured truck's roll parameters
#: (:mod:`roll_predictor.roll_adaptation`) or the load fraction between two presets (here).
MODELS: tuple[str, ...] = ("configured", "presets")


@dataclass(frozen=True)
class LoadEstimationConfig:
    """Configuration of the online load estimation (parameters ``load_estimation.*``).

    Read-only settings are fixed at start-up: the method and load model, and what the estimator
    builds once (band-pass, excitation filter, bounds, prior, replay window); the others are
    read at every step, so the node applies them at run time.
    """

    PREFIX = "load_estimation"

    enabled: bool = setting(
        "learn the truck online (off: the configured vehicle is used as is); needs the "
        "roll-rate gyro on the sprung mass (imu.mounting body or gravity_compensated, "
        "imu.use_roll_rate true): without it nothing is learned and /diagnostics says why",
        read_only=True, default=True)
    model: str = setting(
        "what is learned: configured (the configured vehicle's h_s, roll stiffness and roll "
        "damping) or presets (the load fraction between empty_preset and full_preset); see "
        "docs/load_estimation.md", choices=MODELS, read_only=True, default="configured")
    method: str = setting(
        "estimator of the roll moment with model presets: rls (recursive least squares with "
        "forgetting) or ekf (output-error extended Kalman filter); see "
        "docs/load_estimation.md", choices=METHODS, read_only=True, default="rls")
    empty_preset: str = setting(
        "vehicle preset of load fraction 0 (the load model)", choices=tuple(PRESETS),
        read_only=True, default="paper_unloaded")
    full_preset: str = setting(
        "vehicle preset of load fraction 1", choices=tuple(PRESETS), read_only=True,
        default="paper_loaded")
    forgetting_time: float = setting(
        "RLS forgetting time constant of excited driving", "s", 1.0, 1.0e5, default=120.0)
    equation_noise_std: float = setting(
        "RLS equation-error standard deviation per sample", "N m", 0.001, 1.0e7, default=300.0)
    random_walk: float = setting(
        "EKF random walk of the load fraction while excited", "1/sqrt(s)", 0.0, 10.0, default=0.02)
    sample_period: float = setting(
        "sample period of the learners: their band-pass, excitation gate and regression step "
        "once per period, on the period's inputs (decorrelates the band-passed samples)", "s",
        0.001, 10.0, default=0.1)
    band_low: float = setting(
        "high-pass corner of the regression band-pass", "Hz", 0.001, 5.0, read_only=True,
        default=0.03)
    band_high: float = setting(
        "low-pass corner of the regression band-pass", "Hz", 0.05, 50.0, read_only=True,
        default=1.5)
    excitation_window: float = setting(
        "time constant of the excitation RMS", "s", 0.05, 600.0, read_only=True, default=2.0)
    min_lateral_excitation: float = setting(
        "minimum RMS of the band-passed kinematic lateral acceleration (speed x yaw rate)",
        "m/s^2", 0.0, 20.0, default=0.25)
    min_roll_rate_excitation: float = setting(
        "minimum RMS of the band-passed roll rate", "rad/s", 0.0, 1.0, default=0.0005)
    min_speed: float = setting("no learning below this speed", "m/s", 0.0, 100.0, default=1.0)
    max_ltr: float = setting(
        "no learning while the filter's |LTR| exceeds this", "", 0.05, 2.0, default=0.6)
    update_period: float = setting(
        "period (message time) of feeding the vehicle back to the filter", "s", 0.01, 3600.0,
        default=1.0)
    min_relative_change: float = setting(
        "feed back only when a vehicle field changed by more than this fraction", "", 0.0, 1.0,
        default=0.01)
    rebuild_change: float = setting(
        "a feedback that changes the roll gradient m_s h_s / (K_phi - m_s g h_s) by more than "
        "this fraction rebuilds the filter from its "
        "checkpoint at a moment without lateral excitation (see checkpoint_std), replaying the "
        "samples since with the new vehicle (what the wrong vehicle taught the filter's "
        "accelerometer bias and side slip in the meantime is discarded)", "", 0.0, 10.0,
        default=0.0)
    max_rebuild_time: float = setting(
        "longest replay; older checkpoints are dropped (plain swap)", "s", 0.0, 600.0,
        read_only=True, default=30.0)
    rebuild_steps_per_update: int = setting(
        "recorded filter steps a rebuild replays per live filter step (a shadow filter catches up "
        "while the live one runs on with the new vehicle and takes over its state when it has; "
        "the backlog shrinks by this minus one per step, so a rebuild takes max_rebuild_time / "
        "(this - 1) at most, whatever the IMU rate)", "", 2, 100000, default=25)
    checkpoint_std: float = setting(
        "the rebuild checkpoint moves on only while the h_s standard deviation is at most this "
        "(model configured: the roll gradient's, relative, at most this / h_s): "
        "before, the filter's state (above all its accelerometer bias) is shaped by a vehicle "
        "that may be wrong, so a rebuild goes back to the start of the drive (or the oldest "
        "unexcited step within max_rebuild_time)", "m", 0.0, 5.0, default=0.05)
    min_roll_moment_arm: float = setting(
        "lower bound of the estimate", "m", 0.01, 5.0, read_only=True, default=0.3)
    max_roll_moment_arm: float = setting(
        "upper bound of the estimate", "m", 0.01, 5.0, read_only=True, default=1.2)
    initial_std: float = setting(
        "prior standard deviation of h_s around the configured vehicle (model presets)", "m",
        0.001, 5.0, read_only=True, default=0.3)
    arm_prior_std: float = setting(
        "relative prior standard deviation of h_s (model configured)", "", 0.01, 2.0,
        read_only=True, default=0.3)
    stiffness_prior_std: float = setting(
        "relative prior standard deviation of the roll stiffness (model configured)", "", 0.01,
        2.0, read_only=True, default=0.5)
    damping_prior_std: float = setting(
        "relative prior standard deviation of the roll damping (model configured)", "", 0.01,
        2.0, read_only=True, default=0.7)
    significance: float = setting(
        "model configured: keep the configured vehicle until the learned roll gradient is more "
        "than this many of its standard deviations from the configured one, the learned one "
        "from then on (0: always the learned vehicle); see docs/load_estimation.md",
        "", 0.0, 10.0, default=2.0)
    hysteresis: float = setting(
        "model configured: once the configured gradient is rejected, the fed-back vehicle "
        "changes only when the learned h_s, K_phi, C_phi have moved more than this many "
        "posterior standard deviations from it (Mahalanobis distance), or the roll gradient is "
        "known twice as well as when it was fed (0: every change; 4 keeps a long drive's "
        "vehicle, see docs/load_estimation.md)", "", 0.0, 100.0, default=0.0)
    roll_noise_std: float = setting(
        "floor of the regression's band-passed roll error per sample (model configured; the "
        "RMS of its residuals is used above it)", "rad", 1.0e-6, 0.1, default=2.0e-4)

    def __post_init__(self) -> None:
        """Validate every field; ``ValueError`` names ``load_estimation.<field>`` and range."""
        check_settings(self)
        if self.min_roll_moment_arm >= self.max_roll_moment_arm:
            raise ValueError(f"load_estimation.min_roll_moment_arm = "
                             f"{self.min_roll_moment_arm} m must be below "
                             f"load_estimation.max_roll_moment_arm = "
                             f"{self.max_roll_moment_arm} m")
        if self.band_low >= self.band_high:
            raise ValueError(f"load_estimation.band_low = {self.band_low} Hz must be below "
                             f"load_estimation.band_high = {self.band_high} Hz")

    @classmethod
    def from_mapping(cls, values: dict[str, Any]) -> "LoadEstimationConfig":
        """Build from ``{field: value}`` (e.g. the node's ``load_estimation.*`` parameters)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"unknown load_estimation parameter(s) {unknown}; known: "
                             f"{sorted(known)}")
        return replace(cls(), **values)


# --------------------------------------------------------------------------- load model


class LoadModel:
    """Vehicle as a function of the payload fraction ``lambda`` between two load cases.

    ``lambda = 0`` is ``empty``, ``1`` is ``full``; values outside [0, 1] extrapolate. All
    fields are linear in ``lambda`` except ``roll_moment_arm`` and the axle distances, which
    follow from the linear first moments ``m_s h_s`` and ``m l_f`` (module docstring).
    """

    def __init__(self, empty: VehicleParams, full: VehicleParams) -> None:
        self.empty, self.full = empty, full
        self.moment0 = _moment(empty)
        self.dmoment = _moment(full) - self.moment0
        if abs(self.dmoment) < 1e-6 * max(abs(self.moment0), 1.0):
            raise ValueError("load model: the two load cases have the same roll moment "
                             "sprung_mass*roll_moment_arm, so the load is not identifiable")

    @classmethod
    def from_config(cls, config: LoadEstimationConfig) -> "LoadModel":
        """Load model of the configured presets."""
        return cls(PRESETS[config.empty_preset], PRESETS[config.full_preset])

    def fraction(self, moment: float) -> float:
        """Load fraction of a roll moment ``m_s h_s`` [kg m]."""
        return (moment - self.moment0) / self.dmoment

    def moment(self, fraction: float) -> float:
        """Roll moment ``m_s h_s`` [kg m] at a load fraction."""
        return self.moment0 + fraction * self.dmoment

    def _linear(self, name: str, fraction: float) -> float:
        a, b = getattr(self.empty, name), getattr(self.full, name)
        return a + fraction * (b - a)

    def affine(self, name: str) -> tuple[float, float]:
        """``(c0, c1)`` with field ``name`` = ``c0 + c1 theta`` along the model."""
        a, b = getattr(self.empty, name), getattr(self.full, name)
        slope = (b - a) / self.dmoment
        return a - slope * self.moment0, slope

    def roll_moment_arm(self, moment: float) -> float:
        """Roll moment arm h_s [m] of a roll moment [kg m]."""
        return moment / self._linear("sprung_mass", self.fraction(moment))

    def arm_slope(self, moment: float) -> float:
        """Return the derivative d h_s / d theta [m per kg m] at a roll moment."""
        ms = self._linear("sprung_mass", self.fraction(moment))
        dms = (self.full.sprung_mass - self.empty.sprung_mass) / self.dmoment
        return (ms - moment * dms) / ms ** 2

    def moment_of_arm(self, arm: float) -> float:
        """Roll moment [kg m] whose roll moment arm is ``arm`` [m] (inverse of the above)."""
        ms0, ms1 = self.empty.sprung_mass, self.full.sprung_mass
        fraction = (arm * ms0 - self.moment0) / (self.dmoment - arm * (ms1 - ms0))
        return self.moment(fraction)

    def vehicle(self, fraction: float) -> VehicleParams:
        """Return the vehicle at a load fraction (validated; ``ValueError`` if unphysical)."""
        values = {name: self._linear(name, fraction) for name in FIELD_NAMES}
        wheelbase = values["cg_to_front_axle"] + values["cg_to_rear_axle"]
        mass_lf = self._linear_product("mass", "cg_to_front_axle", fraction)
        values["cg_to_front_axle"] = mass_lf / values["mass"]
        values["cg_to_rear_axle"] = wheelbase - values["cg_to_front_axle"]
        values["roll_moment_arm"] = self.moment(fraction) / values["sprung_mass"]
        return VehicleParams(**values)

    def _linear_product(self, a: str, b: str, fraction: float) -> float:
        p0 = getattr(self.empty, a) * getattr(self.empty, b)
        p1 = getattr(self.full, a) * getattr(self.full, b)
        return p0 + fraction * (p1 - p0)


def _moment(vehicle: VehicleParams) -> float:
    return vehicle.sprung_mass * vehicle.roll_moment_arm


def updated_vehicle(model: LoadModel, moment: float) -> VehicleParams:
    """Turn a roll-moment estimate [kg m] into the load model's vehicle."""
    return model.vehicle(model.fraction(moment))


def relative_change(old: VehicleParams, new: VehicleParams) -> float:
    """Largest relative change of any field between two vehicles."""
    return max(abs(getattr(new, n) - getattr(old, n)) / max(abs(getattr(old, n)), 1e-9)
               for n in FIELD_NAMES)


# --------------------------------------------------------------------------- signals


class BandPass:
    """State-variable band-pass ``s^k w_l^2 / ((s + w_h)^2 (s + w_l)^2)``, k = 0..3.

    Filters several input columns at once; outputs per column the band-passed integral,
    value, derivative and second derivative of the input (pass-band gain one for k = 1).
    Exact discretisation per step of an input that is constant or linear over the step (a
    first-order-hold ramp), cached by step.
    """

    def __init__(self, low_hz: float, high_hz: float, columns: int) -> None:
        wh, wl = 2 * math.pi * low_hz, 2 * math.pi * high_hz
        d = np.polymul(np.polymul([1.0, wh], [1.0, wh]), np.polymul([1.0, wl], [1.0, wl]))
        self.gain = wl * wl
        self.a = np.zeros((4, 4))
        self.a[:3, 1:] = np.eye(3)
        self.a[3] = -d[:0:-1]
        self.d0 = float(d[-1])
        self.z = np.zeros((4, columns))
        self.started = False
        self._cache: OrderedDict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()

    def _discrete(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(F, g0, g1)``: ``z(dt) = F z(0) + g0 u + g1 slope`` for the input ``u + slope s``."""
        key = round(dt * 1e7)
        if key not in self._cache:
            m = np.zeros((6, 6))  # states z, then the input and its slope
            m[:4, :4], m[3, 4], m[4, 5] = self.a * dt, dt, dt
            e = expm(m)
            self._cache[key] = (e[:4, :4], e[:4, 4], e[:4, 5])
            if len(self._cache) > 64:
                self._cache.popitem(last=False)
        return self._cache[key]

    def restart(self) -> None:
        """Forget the history; the next input starts the filter in its steady state."""
        self.started = False

    def step(self, dt: float, u: np.ndarray, initial: np.ndarray | None = None,
             slope: np.ndarray | None = None) -> np.ndarray:
        """Advance by ``dt`` [s] with input ``u`` (one value per column); returns (4, columns).

        The input over the step is ``u + slope s`` for ``s`` in ``[0, dt]`` [s] (``slope`` per
        column [1/s], default none: held). Row k is the band-passed k-th derivative of the
        integral, i.e. row 0 is the integral, row 1 the value, row 2 the derivative and row 3
        the second derivative. On the first step after a restart the filter starts in the
        steady state of the constant input ``initial`` (default ``u``).
        """
        if not self.started:
            self.z[:] = 0.0
            self.z[0] = (u if initial is None else initial) / self.d0
            self.started = True
        else:
            f, g0, g1 = self._discrete(dt)
            self.z = f @ self.z + np.outer(g0, u)
            if slope is not None:
                self.z += np.outer(g1, slope)
        return self.gain * self.z


class Excitation:
    """Exponentially weighted RMS of band-passed signals over a time constant [s]."""

    def __init__(self, window: float, size: int) -> None:
        self.window = window
        self.mean_square = np.zeros(size)

    def step(self, dt: float, values: np.ndarray, previous: np.ndarray | None = None
             ) -> np.ndarray:
        """Add the signals over ``dt`` [s]; returns the current RMS per signal.

        Over the step the signals are ``values`` held, or, with ``previous``, the straight line
        from ``previous`` to ``values`` (its mean square: ``(a² + a b + b²) / 3``).
        """
        alpha = 1.0 - math.exp(-dt / self.window)
        square = (np.square(values) if previous is None
                  else (previous * previous + previous * values + values * values) / 3.0)
        self.mean_square += alpha * (square - self.mean_square)
        return np.sqrt(self.mean_square)

    def reset(self) -> None:
        """Forget the history (no excitation)."""
        self.mean_square[:] = 0.0


@dataclass(frozen=True)
class RollRegression:
    """Coefficients of ``y = theta x`` on the band-passed roll equation (module docstring)."""

    k: tuple[float, float]
    c: tuple[float, float]
    i: tuple[float, float]
    lever_arm: float
    gravity_in_x: float

    @classmethod
    def of(cls, model: LoadModel, mounting: ImuMounting) -> "RollRegression":
        """Coefficients for a load model and an IMU mounting."""
        if not mounting.has_roll_rate:
            raise ValueError("load_estimation.enabled = true needs a roll-rate gyro (imu."
                             "mounting 'body' or 'gravity_compensated'), not 'chassis'")
        gravity = GRAVITY if mounting.kind is Mounting.GRAVITY_COMPENSATED else 0.0
        return cls(model.affine("roll_stiffness"), model.affine("roll_damping"),
                   model.affine("roll_inertia"), mounting.lever_arm, gravity)

    def sides(self, roll: np.ndarray, accel: float) -> tuple[float, float]:
        """``(y, x)`` from band-passed ``[phi, phi_dot, phi_ddot]`` and ``a_bp``."""
        phi, rate, acc = roll
        y = self.k[0] * phi + self.c[0] * rate + self.i[0] * acc
        x = (accel + self.gravity_in_x * phi - self.k[1] * phi - self.c[1] * rate
             - (self.i[1] - self.lever_arm) * acc)
        return float(y), float(x)

    def inertia(self, theta: float) -> float:
        """Effective roll inertia ``I_phi(theta) - theta h_imu`` [kg m²]."""
        return self.i[0] + (self.i[1] - self.lever_arm) * theta


class GatedSignals:
    """The band-passed regression signals of both learners and their excitation gate.

    :meth:`step` is called on every filter step; it accumulates the inputs and, every
    ``sample_period`` (the learners' sample instants), band-passes
    ``[gyro_x, acc_y, unit step, V r]`` (the third column: the response to a unit step at the
    restart, the start-up transient; the fourth: the kinematic lateral acceleration, speed times
    yaw rate) over the period in one exact step, and updates the excitation RMS
    (:class:`Excitation`, the band-passed signals taken as linear between two such steps). The
    learners read the band-passed signals only at these instants, so a filter step pays a few
    additions. The input of that step is the straight line fitted (least squares) to the
    period's inputs, i.e. with their mean and first moment: the band-pass output then equals
    that of stepping it on every sample (each held over its step) to 0.1 % of its range on
    truck roll (``test_gated_signals.py``); the plain mean would be 9 % off in the roll
    acceleration. Nothing is aliased: the line keeps the period's integral of the input, and
    the band-pass cuts off far below the sample rate. A ``sample_period`` longer than
    ``1 / (2 pi band_high)`` is band-passed in steps of at most that length
    (:meth:`band_step`).

    :attr:`excited`: the RMS of the band-passed kinematic lateral acceleration and roll rate at
    the latest sample instant reach ``min_lateral_excitation`` / ``min_roll_rate_excitation``,
    and, on this step, speed >= ``min_speed`` and the filter's ``|LTR| <= max_ltr`` (a NaN LTR,
    none computed below ``prediction.min_speed``, does not block: at such speeds the roll
    equation holds and wheel lift is far).
    """

    def __init__(self, config: LoadEstimationConfig) -> None:
        self.band = BandPass(config.band_low, config.band_high, 4)
        self.excitation = Excitation(config.excitation_window, 2)
        self.excited = False
        #: Speed and LTR allow learning (:attr:`excited` without the RMS thresholds).
        self.eligible = False
        self._rms_met = False  # the RMS thresholds at the latest band-pass step
        self._since_sample = 0.0  # [s] since the latest sample instant
        self._span = 0.0  # [s] of input accumulated since the latest band-pass step
        #: Integrals over the span of gyro_x, acc_y, V r (u ds) and of their first moments
        #: (u s ds, s from the span's start)
        self._sums = [0.0] * 6
        self._bp = np.zeros((4, 4))  # band-pass output at the latest band-pass step

    @staticmethod
    def band_step(config: LoadEstimationConfig) -> float:
        """Longest band-pass step [s]: ``1 / (2 pi band_high)``, one radian of its corner."""
        return 1.0 / (2.0 * math.pi * config.band_high)

    def restart(self) -> None:
        """Signal break: restart the band-pass and the excitation RMS."""
        self.band.restart()
        self.excitation.reset()
        self.excited = self.eligible = self._rms_met = False

    def step(self, config: LoadEstimationConfig, dt: float, roll_rate: float,
             lateral_accel: float, yaw_rate: float, speed: float, ltr: float
             ) -> np.ndarray | None:
        """Advance by ``dt`` [s]; at a sample instant return the band-passed rows (4, 4).

        Rows as :meth:`BandPass.step`, columns the four inputs; None between sample instants.
        Inputs: gyro_x [rad/s], acc_y [m/s²], gyro_z [rad/s], speed [m/s] and the filter's LTR.
        """
        turn = speed * yaw_rate
        if not self.band.started:  # starts in the steady state of this step's inputs
            self._bp = self.band.step(0.0, np.array([roll_rate, lateral_accel, 1.0, turn]),
                                      initial=np.array([roll_rate, lateral_accel, 0.0, turn]))
            self._span, self._sums = 0.0, [0.0] * 6
            self._rms_met = self._met(config, np.sqrt(self.excitation.mean_square))
        else:
            sums, mid = self._sums, self._span + 0.5 * dt  # the step's own moment arm
            sums[0] += roll_rate * dt
            sums[1] += lateral_accel * dt
            sums[2] += turn * dt
            sums[3] += roll_rate * dt * mid
            sums[4] += lateral_accel * dt * mid
            sums[5] += turn * dt * mid
            self._span += dt
        self._since_sample += dt
        sample = self._since_sample + 1e-9 >= config.sample_period
        if sample:
            self._since_sample = 0.0
        if self._span > 0.0 and (sample or self._span + 1e-9 >= self.band_step(config)):
            self._band_pass(config)
        self.eligible = bool(speed >= config.min_speed and not abs(ltr) > config.max_ltr)
        self.excited = self.eligible and self._rms_met
        return self._bp if sample else None

    def _band_pass(self, config: LoadEstimationConfig) -> None:
        """One band-pass step over the accumulated span, input the fitted line; update the RMS.

        The line ``c0 + c1 s`` over ``[0, T]`` with the inputs' integral ``S0`` and first moment
        ``S1``: ``c1 = 12 (S1 - T S0 / 2) / T^3``, ``c0 = S0 / T - c1 T / 2``.
        """
        span, sums = self._span, self._sums
        integral = np.array([sums[0], sums[1], span, sums[2]])  # columns as the band-pass
        moment = np.array([sums[3], sums[4], 0.5 * span * span, sums[5]])
        slope = 12.0 * (moment - 0.5 * span * integral) / span ** 3
        previous = self._bp[2, ::3]
        self._bp = bp = self.band.step(span, integral / span - 0.5 * span * slope, slope=slope)
        self._rms_met = self._met(config, self.excitation.step(span, bp[2, ::3], previous))
        self._span, self._sums = 0.0, [0.0] * 6

    @staticmethod
    def _met(config: LoadEstimationConfig, rms: np.ndarray) -> bool:
        """Whether the RMS ``[roll rate, V r]`` reach the excitation thresholds."""
        return bool(rms[1] >= config.min_lateral_excitation
                    and rms[0] >= config.min_roll_rate_excitation)


# --------------------------------------------------------------------------- estimators


class LoadEstimator:
    """Common part: load model, band-pass, excitation gate, bounds and outputs.

    Subclasses hold the parameter ``theta = m_s h_s`` [kg m] and its variance and implement
    :meth:`_learn`. Call :meth:`update` once per accepted filter step.
    """

    #: What is learned is fed back from the start (no test against the configured vehicle).
    rejected = True

    def __init__(self, config: LoadEstimationConfig, vehicle: VehicleParams,
                 mounting: ImuMounting = ImuMounting(), model: LoadModel | None = None
                 ) -> None:
        self.config = config
        self.model = model or LoadModel.from_config(config)
        self.regression = RollRegression.of(self.model, mounting)
        self.bounds = tuple(self.model.moment_of_arm(h) for h in
                            (config.min_roll_moment_arm, config.max_roll_moment_arm))
        for name, h in (("min", config.min_roll_moment_arm), ("max", config.max_roll_moment_arm)):
            try:
                updated_vehicle(self.model, self.model.moment_of_arm(h))
            except ValueError as err:
                raise ValueError(f"load_estimation.{name}_roll_moment_arm = {h} m gives an "
                                 f"unphysical vehicle on the load model: {err}") from None
        self.theta = float(np.clip(_moment(vehicle), *self.bounds))
        self.variance = (config.initial_std / self.model.arm_slope(self.theta)) ** 2
        self.signals = GatedSignals(config)
        self.updates = 0

    @property
    def excited(self) -> bool:
        """Whether the latest step was excited enough to learn from."""
        return self.signals.excited

    # ----------------------------------------------------------------------- per step
    def restart(self) -> None:
        """Signal break (filter reset or gap): restart the signal filters, keep the estimate."""
        self.signals.restart()
        self._restart()

    def update(self, dt: float, roll_rate: float, lateral_accel: float, yaw_rate: float,
               speed: float, ltr: float = 0.0) -> bool:
        """Feed one step; return whether theta was learned.

        ``dt`` [s] since the previous step, gyro_x [rad/s], acc_y [m/s²] and gyro_z [rad/s]
        (vehicle frame, raw), speed [m/s] and the filter's LTR.
        """
        bp = self.signals.step(self.config, dt, roll_rate, lateral_accel, yaw_rate, speed, ltr)
        learned = self._learn(dt, bp, roll_rate, lateral_accel, self.excited)
        self.theta = float(np.clip(self.theta, *self.bounds))
        self.updates += int(learned)
        return learned

    def _learn(self, dt: float, bp: np.ndarray | None, roll_rate: float, lateral_accel: float,
               excited: bool) -> bool:
        """Learn from one step.

        ``bp`` is the band-pass output at a sample instant (every ``sample_period``; rows:
        integral, value, rate, acceleration; columns: roll rate, lateral specific force, unit
        step), None between them.
        """
        raise NotImplementedError

    def _restart(self) -> None:
        """Restart the subclass's signal state (hook)."""

    # ----------------------------------------------------------------------- outputs
    @property
    def roll_moment_std(self) -> float:
        """Standard deviation of the roll moment ``m_s h_s`` [kg m]."""
        return math.sqrt(self.variance)

    @property
    def settled(self) -> bool:
        """Whether h_s is known to ``checkpoint_std`` [m] (the rebuild checkpoint may move)."""
        return self.roll_moment_arm_std <= self.config.checkpoint_std

    @property
    def load_fraction(self) -> float:
        """Estimated load fraction (0: empty case, 1: full case)."""
        return self.model.fraction(self.theta)

    @property
    def load_fraction_std(self) -> float:
        """Standard deviation of the load fraction."""
        return math.sqrt(self.variance) / abs(self.model.dmoment)

    @property
    def roll_moment_arm(self) -> float:
        """Estimated roll moment arm h_s [m]."""
        return self.model.roll_moment_arm(self.theta)

    @property
    def roll_moment_arm_std(self) -> float:
        """Standard deviation of the roll moment arm [m] (linearised)."""
        return abs(self.model.arm_slope(self.theta)) * math.sqrt(self.variance)

    def vehicle(self) -> VehicleParams:
        """Return the load model's vehicle at the current estimate."""
        return updated_vehicle(self.model, self.theta)


class RlsLoadEstimator(LoadEstimator):
    """Recursive least squares with forgetting on ``y = theta x`` (module docstring).

    Two nuisance parameters absorb the start-up transient of the band-pass (it starts from
    the steady state of the first, noisy, sample; its slow high-pass would otherwise bias the
    first tens of seconds): the unknown gyro and accelerometer steps times the filter's
    unit-step response. Forgetting applies to theta only, so the nuisance variances, whose
    regressors decay to zero, cannot wind up.
    """

    #: Prior standard deviations of the start-up gyro [rad/s] and accelerometer [m/s²] steps.
    _STEP_STD = (0.01, 0.3)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._restart()

    def _restart(self) -> None:
        self.nuisance = np.zeros(2)
        self._p = np.zeros((3, 3))
        self._p[1, 1] = (self._STEP_STD[0] * self.regression.k[0]) ** 2
        self._p[2, 2] = (self._STEP_STD[1] * self.bounds[1]) ** 2

    def _learn(self, dt: float, bp: np.ndarray | None, roll_rate: float, lateral_accel: float,
               excited: bool) -> bool:
        cfg = self.config
        if bp is None or not excited:
            return False
        y, x = self.regression.sides(bp[1:, 0], float(bp[2, 1]))
        step_y, _ = self.regression.sides(bp[1:, 2], 0.0)
        phi = np.array([x, step_y, float(bp[2, 2])])
        p = self._p
        p[0, 0] = self.variance
        p[0, :] *= self._forget
        p[:, 0] *= self._forget
        params = np.r_[self.theta, self.nuisance]
        ph = p @ phi
        gain = ph / (float(phi @ ph) + cfg.equation_noise_std ** 2)
        params += gain * (y - float(phi @ params))
        self._p = p - np.outer(gain, ph)
        self.theta, self.nuisance = float(params[0]), params[1:]
        self.variance = float(self._p[0, 0])
        return True

    @property
    def _forget(self) -> float:
        """Per-sample inflation of theta's standard deviation (exponential forgetting)."""
        return math.exp(0.5 * self.config.sample_period / self.config.forgetting_time)


class EkfLoadEstimator(LoadEstimator):
    """Output-error EKF on ``[phi, phi_dot, theta, b_gx]`` driven by acc_y (module docstring).

    The roll angle here is the integral of the roll rate (its offset absorbs the constant
    accelerometer bias and road bank); only theta is reported.
    """

    _GYRO_STD = 0.003  # rad/s per sample
    _ACCEL_STD = 0.08  # m/s² per sample
    _BIAS_PSD = 1.0e-8  # (rad/s)²/s

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._restart()

    def _restart(self) -> None:
        self.x = np.zeros(4)
        self._p_roll = np.diag([0.05 ** 2, 0.05 ** 2, 0.0, 0.01 ** 2])
        self.started = False

    def _learn(self, dt: float, bp: np.ndarray | None, roll_rate: float, lateral_accel: float,
               excited: bool) -> bool:
        if not self.started:
            self.x[:] = (0.0, roll_rate, self.theta, 0.0)
            self.started = True
            self._covariance = self._p_roll.copy()
            self._covariance[2, 2] = self.variance
        self.x[2] = self.theta
        self._covariance[2, 2] = self.variance
        self._predict(dt, lateral_accel, excited)
        self._correct(roll_rate, excited)
        self.theta, self.variance = float(self.x[2]), float(self._covariance[2, 2])
        return excited

    def _predict(self, dt: float, accel: float, excited: bool) -> None:
        reg = self.regression
        phi, rate, theta, _ = self.x
        inertia = reg.inertia(theta)
        u = accel + reg.gravity_in_x * phi
        stiff = reg.k[0] + reg.k[1] * theta
        damp = reg.c[0] + reg.c[1] * theta
        moment = theta * u - stiff * phi - damp * rate
        acc = moment / inertia
        jac = np.zeros((4, 4))
        jac[0, 1] = 1.0
        jac[1, 0] = (reg.gravity_in_x * theta - stiff) / inertia
        jac[1, 1] = -damp / inertia
        jac[1, 2] = ((u - reg.k[1] * phi - reg.c[1] * rate) / inertia
                     - moment * (reg.i[1] - reg.lever_arm) / inertia ** 2)
        f = np.eye(4) + jac * dt + 0.5 * (jac @ jac) * dt * dt
        self.x = self.x + np.array([rate + 0.5 * acc * dt, acc, 0.0, 0.0]) * dt
        q = np.zeros((4, 4))
        q[1, 1] = (theta * self._ACCEL_STD / inertia) ** 2 * dt  # accelerometer noise as input
        q[3, 3] = self._BIAS_PSD * dt
        if excited:
            q[2, 2] = (self.config.random_walk * self.model.dmoment) ** 2 * dt
        self._covariance = f @ self._covariance @ f.T + q

    def _correct(self, roll_rate: float, excited: bool) -> None:
        h = np.array([0.0, 1.0, 0.0, 1.0])
        p = self._covariance
        s = float(h @ p @ h) + self._GYRO_STD ** 2
        gain = p @ h / s
        if not excited:
            gain[2] = 0.0  # Schmidt update: theta and its variance stay as they are
        self.x = self.x + gain * (roll_rate - float(h @ self.x))
        i_kh = np.eye(4) - np.outer(gain, h)
        self._covariance = i_kh @ p @ i_kh.T + np.outer(gain, gain) * self._GYRO_STD ** 2


_CLASSES = {"rls": RlsLoadEstimator, "ekf": EkfLoadEstimator}


def make_estimator(config: LoadEstimationConfig, vehicle: VehicleParams,
                   mounting: ImuMounting = ImuMounting()) -> LoadEstimator:
    """Make the configured method's estimator, starting from ``vehicle``'s roll moment."""
    return _CLASSES[config.method](config, vehicle, mounting)
