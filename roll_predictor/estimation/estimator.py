"""Kalman filter for side slip, yaw rate, roll rate and roll angle (filterpy, no rclpy).

State ``[beta, r, phi_dot, phi, d_F, d_M, theta, theta_dot, b_ay, b_gz (, b_gx)]``: the 3-DOF
model state of :mod:`roll_predictor.model`; tyre-force disturbances d_F [N] (lateral force) and
d_M [N m] (yaw moment), first-order Gauss-Markov processes that carry what the linear tyres get
wrong (friction saturation, load sensitivity) for as long as it persists; the road bank theta
[rad] (> 0 left side up) and its rate [rad/s]; and random-walk sensor biases: lateral
accelerometer bias b_ay [m/s²], yaw-gyro bias b_gz [rad/s], and roll-gyro bias b_gx [rad/s] when
the roll-rate channel is used.

The disturbances enter the lateral and yaw equations of motion, ``M x' = K x + F delta +
[d_F, d_M, 0, 0]``, so through the mass matrix they also drive roll exactly as a real lateral
force does. The bank enters the same way as gravity does on a banked road: a lateral force
``-m g theta`` on the whole vehicle and a roll moment ``m_s g h_s theta`` on the sprung mass
(so the body leans towards the low side by ``m_s g h_s theta / (K_phi - m_s g h_s)``), and the
measurements see it as the IMU does: ``g sin(phi + theta)`` in the specific force and
``theta_dot`` in the roll rate (:mod:`roll_predictor.measurement`). Its rate is a Gauss-Markov
process of a few seconds (a bank comes and goes over a road's transition length) and the bank
itself relaxes to a level road over ``bank_time_constant``, whereas the accelerometer bias only
drifts slowly (a small random walk): what changes over seconds and shows in the roll gyro is
bank, what stays for minutes regardless of the road is bias.

The roll model is that of the body the IMU is on: with ``imu.cab_roll_gradient`` (an IMU on an
air-suspended cab) the frame's roll stiffness is lowered to the roll gradient of frame plus cab
(:meth:`~.measurement.ImuMounting.roll_model`). Measurements see only the sum of body roll and
bank, and the roll model alone tells them apart: a body that rolls more than modelled (a cab
left out rolls 2-3 times the frame) has its excess roll rate at a turn's entry taken for a bank
rate, and a bank wrong by the cab's roll through the turn.

Prediction uses the exact ZOH discretisation of the augmented model at the measured step and
current speed with the steering angle as input; white process noise is unmodelled lateral
force [N], yaw moment [N m] and roll moment [N m] through the mass matrix, steering error
[rad], the disturbance, bank-rate and bias drives, all discretised with Van Loan. Updates are
linearised at the prediction (extended update, needed for the ``cos(phi)``/``sin(phi)`` terms of
a body-fixed IMU); prediction is filterpy's ``predict``, the update is filterpy's Joseph form
written out so that the innovation covariance computed for the gate is reused (one small inverse
per step). Each channel's normalised innovation is gated on a chi-square threshold. Both run as
compiled kernels (:mod:`roll_predictor.kernels.kalman`; a test holds them to filterpy's own
``predict`` and ``KalmanFilter.update`` to 1e-12).

Low speed: the 3-DOF model's ``1/V`` terms (tyre slip from ``v_y / V`` and ``l r / V``) hold
down to ``min_speed``. Below it a second filter of the same state runs on the kinematic
relations (``RollEstimator(..., kinematic=True)``, :func:`kinematic_model`): side slip
``beta = l_r r / V`` (small-angle ``atan``) and yaw rate ``r = V delta / L``, both followed
within :data:`KINEMATIC_TIME_CONSTANT`, and roll from the measurements alone, the roll rate a
random walk of spectral density ``filter.kinematic_roll_accel_psd`` (no roll stiffness, no roll
moment: what the roll gyro and the gravity term of the lateral specific force show); the road
bank is held (nothing tells it from roll without the roll model). The 3-DOF filter runs down to
:data:`KINEMATIC_SPEED_RATIO` ``* min_speed``; in between both run and the pipeline publishes
their mixture with the dynamic share :func:`model_blend` (a smoothstep of speed), so the
switch leaves no step; a filter that starts takes over the state and covariance of the one
running (:mod:`roll_predictor.pipeline`). Only below ``standstill_speed`` is nothing propagated
and the estimate inactive; a filter re-enters (a restart, below) once the speed is back
above its lowest speed plus ``speed_hysteresis``.
At rest the gyros read their biases (:meth:`RollEstimator.standstill_update`): the kinematic
roll integrates the roll gyro, so a roll-gyro bias learned before driving off keeps it from
drifting where the roll model does not pin it.

A (re)start (:meth:`RollEstimator.reset` with ``keep_biases``: after a gap, a time jump, an
input outage, standstill; not the divergence guard's in-place :meth:`RollEstimator.restart`,
which leaves the slow states free to correct themselves) keeps what is learnt over minutes
(road bank and sensor biases, with their covariance) and, in a turn, starts the motion states
from the first IMU sample: the yaw rate from the yaw gyro less its bias, side slip and roll at the
model's steady-state ratios to it (the straight-ahead state is degrees off in a turn, and an
innovation that far outside the initial covariance would be shared out to the biases). For
``filter.restart_settle_time`` after a restart (not the first start: nothing is learnt yet
then) the bank and bias states are *considered* (Schmidt-Kalman: their covariance enters
every gain and the covariance stays exact, but their gain rows are zero): while turning, bias,
bank and the tyre-force disturbances are told apart only by slow evidence, so the transient of
the motion states would otherwise settle in the biases and stay there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..kernels import compiler, imu, kalman
from ..model.discrete import DiscreteModelCache, LowSpeedError
from ..model.vehicle import GRAVITY, VehicleParams
from ..model.yaw_roll import (
    BETA,
    PHI,
    PHI_DOT,
    R,
    continuous_matrices,
    mass_matrix,
    steady_roll_gradient,
    steady_state,
)
from ..ranges import check_settings, setting
from . import measurement
from .measurement import ImuMounting

DIST_F, DIST_M, BANK, BANK_RATE, BIAS_AY, BIAS_GZ, BIAS_GX = 4, 5, 6, 7, 8, 9, 10
#: Number of dynamic states ``[beta, r, phi_dot, phi, d_F, d_M]`` (the road bank and the biases
#: follow).
N_DYNAMIC = 6
#: Step resolution [s] of the cached discrete models.
DT_RESOLUTION = 1e-4
#: First index of the sensor biases.
_BIASES = BIAS_AY
#: First index of the slow states (road bank, sensor biases): kept across resets, held while a
#: restart settles.
_SLOW = BANK
#: How the tyre-force disturbances evolve: Gauss-Markov decay (the filter), or held constant.
DISTURBANCE_MODES: tuple[str, ...] = ("decay", "hold")
#: Channel -> index of its sensor bias state.
BIAS_OF = {"lateral_accel": BIAS_AY, "yaw_rate": BIAS_GZ, "roll_rate": BIAS_GX}
#: Time constant [s] with which side slip and yaw rate follow their kinematic values in the
#: low-speed model (a tenth of a second: the tyres' relaxation at walking pace; the yaw gyro
#: corrects the rest).
KINEMATIC_TIME_CONSTANT = 0.1
#: The low-speed model is fully kinematic below this share of ``min_speed``.
KINEMATIC_SPEED_RATIO = 0.5
#: Names of the model in use, by the dynamic model's share (see :func:`model_blend`).
MODEL_MODES: tuple[str, ...] = ("kinematic", "blended", "dynamic")


@dataclass(frozen=True)
class FilterNoise:
    """Noise model of the filter (parameters ``filter.*``).

    Process noise entries are white-noise spectral densities; measurement entries are the
    standard deviation of one sample, used when a message carries no covariance.
    """

    PREFIX = "filter"

    lateral_force_psd: float = setting(
        "process noise: PSD of unmodelled lateral force", "N^2 s", 0.0, 1e12, low_exclusive=True,
        default=1.0e5)
    disturbance_force_std: float = setting(
        "steady-state std of the lateral tyre-force disturbance d_F (Gauss-Markov state)", "N",
        0.0, 1e6, low_exclusive=True, default=2.0e4)
    disturbance_moment_std: float = setting(
        "steady-state std of the yaw-moment disturbance d_M (Gauss-Markov state)", "N m", 0.0, 1e7,
        low_exclusive=True, default=2.0e4)
    disturbance_time_constant: float = setting(
        "correlation time of the tyre-force disturbances", "s", 0.0, 1000.0, low_exclusive=True,
        default=1.0)
    yaw_moment_psd: float = setting(
        "process noise: PSD of unmodelled yaw moment", "(N m)^2 s", 0.0, 1e13, low_exclusive=True,
        default=1.0e5)
    roll_moment_psd: float = setting(
        "process noise: PSD of unmodelled roll moment", "(N m)^2 s", 0.0, 1e13, low_exclusive=True,
        default=1.0e4)
    steer_psd: float = setting(
        "process noise: PSD of the road-wheel angle error", "rad^2 s", 0.0, 1.0,
        low_exclusive=True, default=1.0e-6)
    accel_bias_psd: float = setting(
        "random-walk PSD of the lateral accelerometer bias (slow drift; road bank has its own "
        "state)", "(m/s^2)^2/s", 0.0, 1.0, low_exclusive=True, default=1.0e-5)
    yaw_gyro_bias_psd: float = setting(
        "random-walk PSD of the yaw gyro bias", "(rad/s)^2/s", 0.0, 1.0, low_exclusive=True,
        default=1.0e-8)
    roll_gyro_bias_psd: float = setting(
        "random-walk PSD of the roll gyro bias", "(rad/s)^2/s", 0.0, 1.0, low_exclusive=True,
        default=1.0e-8)
    yaw_rate_std: float = setting(
        "yaw-rate noise std of one sample (when the message has no covariance)", "rad/s", 0.0, 1.0,
        low_exclusive=True, default=0.003)
    roll_rate_std: float = setting(
        "roll-rate noise std of one sample (when the message has no covariance)", "rad/s", 0.0,
        1.0, low_exclusive=True, default=0.003)
    lateral_accel_std: float = setting(
        "lateral specific-force noise std of one sample (when the message has no covariance)",
        "m/s^2", 0.0, 10.0, low_exclusive=True, default=0.08)
    bank_rate_std: float = setting(
        "steady-state std of the road-bank rate (Gauss-Markov state)", "rad/s", 0.0, 1.0,
        low_exclusive=True, default=0.006)
    bank_rate_time_constant: float = setting(
        "correlation time of the road-bank rate (how long a bank transition lasts)", "s", 0.0,
        1000.0, low_exclusive=True, default=2.0)
    bank_time_constant: float = setting(
        "time over which an estimated road bank relaxes to a level road without evidence", "s",
        0.0, 1e6, low_exclusive=True, default=300.0)
    kinematic_yaw_accel_psd: float = setting(
        "low-speed (kinematic) model: PSD of the yaw acceleration beyond the kinematic yaw rate "
        "V delta / L", "(rad/s^2)^2 s", 0.0, 1e3, low_exclusive=True, default=0.05)
    kinematic_roll_accel_psd: float = setting(
        "low-speed (kinematic) model: PSD of the roll acceleration (roll from the gyro and the "
        "gravity term of the specific force, no roll model)", "(rad/s^2)^2 s", 0.0, 1e3,
        low_exclusive=True, default=0.002)

    def __post_init__(self) -> None:
        """Validate: every entry finite, positive and at most its maximum."""
        check_settings(self)

    def measurement_std(self, channel: str) -> float:
        """Default standard deviation of one sample of ``channel``."""
        return float(getattr(self, f"{channel}_std"))


@dataclass(frozen=True)
class EstimatorConfig:
    """Configuration of :class:`RollEstimator` (parameters ``filter.*``, ``imu.*``)."""

    PREFIX = "filter"

    mounting: ImuMounting = ImuMounting()
    use_roll_rate: bool = setting(
        "update with the roll-rate gyro (angular_velocity.x); false for chassis",
        name="imu.use_roll_rate", read_only=True, default=True)
    min_speed: float = setting(
        "lowest speed of the 3-DOF model alone; below it the kinematic low-speed filter is "
        "blended in (alone below half of it)", "m/s", 0.5, 50.0, default=3.0)
    standstill_speed: float = setting(
        "below this speed the estimate is inactive (standstill; the gyros update their biases)",
        "m/s", 0.05, 2.0, default=0.2)
    speed_hysteresis: float = setting(
        "a filter re-enters above its lowest speed (standstill_speed, or half of min_speed for "
        "the 3-DOF one) plus this", "m/s", 0.0, 20.0, default=0.1)
    gate_threshold: float = setting(
        "per-channel chi-square (1 dof) gate on the normalised innovation squared; 0 disables "
        "gating", "", 0.0, 1e6, default=30.0)
    max_consecutive_rejections: int = setting(
        "after this many rejections in a row a channel is accepted again (the pipeline then "
        "drops it as inconsistent or restarts the filter, see docs/faults.md), so a persistent "
        "change is followed instead of ignored", "", 1, 100000, default=25)
    initial_std: tuple[float, float, float, float] = setting(
        "initial standard deviations of beta [rad], r [rad/s], phi_dot [rad/s], phi [rad]", "",
        0.0, low_exclusive=True, ros=False, default=(0.02, 0.05, 0.05, 0.02))
    initial_bias_std: tuple[float, float, float] = setting(
        "initial standard deviations of the sensor biases b_ay [m/s^2], b_gz, b_gx [rad/s] "
        "(the IMU's turn-on bias: its datasheet or calibration)", "", 0.0, 10.0,
        low_exclusive=True, default=(0.5, 0.01, 0.01))
    restart_settle_time: float = setting(
        "after a (re)start of the filter the road bank and sensor biases are held (considered, "
        "not updated) for this long while the motion states converge", "s", 0.0, 60.0,
        default=3.0)
    initial_bank_std: tuple[float, float] = setting(
        "initial standard deviations of the road bank [rad] and its rate [rad/s] where the "
        "filter starts (default: a nearly level, steady road; about the ground's bank where it "
        "is not level: an accelerometer offset at the start is shared between bank and b_ay "
        "by these priors; used when the filter starts)", "", 0.0, 1.0, low_exclusive=True,
        default=(0.002, 0.0005))
    noise: FilterNoise = FilterNoise()

    def __post_init__(self) -> None:
        """Validate ranges; ``ValueError`` names the field."""
        check_settings(self)
        if self.use_roll_rate and not self.mounting.has_roll_rate:
            raise ValueError("imu.use_roll_rate = true needs a mounting with a roll-rate "
                             "channel (imu.mounting 'body' or 'gravity_compensated')")
        if self.standstill_speed >= self.min_speed:
            raise ValueError(f"filter.standstill_speed = {self.standstill_speed} m/s must be "
                             f"below filter.min_speed = {self.min_speed} m/s")


@dataclass(frozen=True)
class UpdateReport:
    """Outcome of one measurement update.

    Attributes:
        accepted: channels used.
        rejected: channels refused by the innovation gate.
        nis: normalised innovation squared of the accepted channels jointly (nan when none).
        dof: number of accepted channels.
        readmitted: ``(channel, its own normalised innovation squared)`` of the accepted
            channels the gate let through only because they had been rejected
            ``max_consecutive_rejections`` times in a row.
    """

    accepted: tuple[str, ...]
    rejected: tuple[str, ...]
    nis: float
    dof: int
    readmitted: tuple[tuple[str, float], ...] = ()


def dynamic_model(vehicle: VehicleParams, speed: float, noise: FilterNoise,
                  disturbance: str = "decay", driven: bool = True
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A, B, Qc)`` of ``[beta, r, phi_dot, phi, d_F, d_M]`` at ``speed`` [m/s].

    The 3-DOF model with the tyre-force disturbances entering the lateral and yaw equations
    through the mass matrix; white lateral force, yaw moment, roll moment and steering noise.
    ``disturbance = 'decay'`` makes d_F, d_M first-order Gauss-Markov processes (time constant
    and stationary spread from ``noise``; ``driven = False`` leaves out their driving noise, so
    they only relax towards zero); ``'hold'`` keeps them constant and noise-free.
    """
    if disturbance not in DISTURBANCE_MODES:
        raise ValueError(f"disturbance = {disturbance!r} must be one of {DISTURBANCE_MODES}")
    n = N_DYNAMIC
    a4, b4 = continuous_matrices(vehicle, speed)
    forcing = force_response(vehicle, speed)
    a = np.zeros((n, n))
    a[:4, :4] = a4
    a[:4, DIST_F:DIST_M + 1] = forcing[:, :2]
    b = np.zeros(n)
    b[:4] = b4
    psd = np.diag([noise.lateral_force_psd, noise.yaw_moment_psd, noise.roll_moment_psd])
    qc = np.zeros((n, n))
    qc[:4, :4] = forcing @ psd @ forcing.T + noise.steer_psd * np.outer(b4, b4)
    if disturbance == "decay":
        tau = noise.disturbance_time_constant
        a[DIST_F, DIST_F] = a[DIST_M, DIST_M] = -1.0 / tau
        if driven:
            qc[DIST_F, DIST_F] = 2.0 * noise.disturbance_force_std ** 2 / tau
            qc[DIST_M, DIST_M] = 2.0 * noise.disturbance_moment_std ** 2 / tau
    return a, b, qc


def kinematic_model(vehicle: VehicleParams, speed: float, noise: FilterNoise
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A, B, Qc)`` of ``[beta, r, phi_dot, phi, d_F, d_M]`` at low ``speed``.

    The kinematic relations of a vehicle rolling without tyre slip, followed within
    :data:`KINEMATIC_TIME_CONSTANT` ``tau``: ``beta' = (l_r r / V - beta) / tau`` and
    ``r' = (V delta / L - r) / tau`` plus white yaw acceleration (``kinematic_yaw_accel_psd``);
    roll rate a random walk (``kinematic_roll_accel_psd``), so roll comes from the roll gyro
    and the gravity term of the specific force, not from a roll model. The a_y output row of
    these matrices is ``V r + (l_r r - V beta) / tau``, i.e. ``V r + l_r r'`` once beta follows.
    The tyre-force disturbances only decay (no tyre forces here).
    """
    n = N_DYNAMIC
    tau = KINEMATIC_TIME_CONSTANT
    a = np.zeros((n, n))
    b = np.zeros(n)
    qc = np.zeros((n, n))
    a[BETA, BETA] = a[R, R] = -1.0 / tau
    a[BETA, R] = vehicle.cg_to_rear_axle / (speed * tau)
    b[R] = speed / (vehicle.wheelbase * tau)
    a[PHI, PHI_DOT] = 1.0
    qc[R, R] = noise.kinematic_yaw_accel_psd
    qc[PHI_DOT, PHI_DOT] = noise.kinematic_roll_accel_psd
    a[DIST_F, DIST_F] = a[DIST_M, DIST_M] = -1.0 / noise.disturbance_time_constant
    return a, b, qc


def model_blend(speed: float, config: "EstimatorConfig") -> float:
    """Share of the dynamic model [0, 1] at ``speed`` [m/s] (the rest is the kinematic one).

    1 from ``config.min_speed`` up, 0 below ``KINEMATIC_SPEED_RATIO * min_speed``, a
    smoothstep ``3 s² - 2 s³`` in between (continuous with a continuous slope).
    """
    high = config.min_speed
    low = KINEMATIC_SPEED_RATIO * high
    if speed >= high:
        return 1.0
    if speed <= low:
        return 0.0
    u = (speed - low) / (high - low)
    return u * u * (3.0 - 2.0 * u)


def force_response(vehicle: VehicleParams, speed: float) -> np.ndarray:
    """Return ``M^-1`` (4 x 3) at ``speed`` [m/s]: the mass-matrix form's input columns.

    Column j is the response of ``[beta', r', phi'', phi']`` to a unit lateral force [N], yaw
    moment [N m] or roll moment [N m].
    """
    return np.linalg.inv(mass_matrix(vehicle, speed))[:4, :3]


def bank_forcing(vehicle: VehicleParams, speed: float) -> np.ndarray:
    """Column of ``[beta, r, phi_dot, phi]'`` per radian of road bank at ``speed`` [m/s].

    Gravity on a road banked by ``theta`` (> 0 left side up): lateral force ``-m g theta`` on
    the whole vehicle and roll moment ``m_s g h_s theta`` on the sprung mass, through the mass
    matrix (small angles).
    """
    forcing = force_response(vehicle, speed)
    moment = vehicle.sprung_mass * vehicle.roll_moment_arm
    return GRAVITY * (moment * forcing[:, 2] - vehicle.mass * forcing[:, 0])


def roll_forcing(vehicle: VehicleParams, speed: float) -> np.ndarray:
    """Response ``M^-1 e_roll`` of ``[beta', r', phi'', phi']`` to a unit roll moment [1/(N m)]."""
    return force_response(vehicle, speed)[:, 2]


def roll_moment_noise_psd(vehicle: VehicleParams, moment_std: float, specific_force: float
                          ) -> float:
    """White roll-moment PSD [(N m)² s] standing for an uncertain roll moment ``m_s h_s``.

    A roll-moment error ``d_theta`` [kg m] makes the roll equation's moment wrong by
    ``d_theta (a_y + g phi)`` (``specific_force = a_y + g phi`` [m/s²]); held, it shifts the
    roll angle by ``d_theta (a_y + g phi) / K'`` with ``K' = K_phi - m_s g h_s``. A white roll
    moment of PSD ``q`` gives the roll mode (``I_phi phi'' + C_phi phi' + K' phi``) the
    stationary variance ``q / (2 C_phi K')``; the PSD of the same roll variance as the error of
    standard deviation ``moment_std`` [kg m] is therefore
    ``q = 2 C_phi / K' (moment_std (a_y + g phi))²``. (The inertia's share of the load,
    which the learner also moves, is left out: it acts only on roll acceleration.)
    """
    stiffness = vehicle.roll_stiffness - vehicle.sprung_mass * GRAVITY * vehicle.roll_moment_arm
    moment = moment_std * specific_force
    return 2.0 * vehicle.roll_damping / stiffness * moment * moment


@dataclass(frozen=True)
class FilterState:
    """A filter's state ``x``, covariance ``P`` and whether it was active (copies)."""

    x: np.ndarray
    P: np.ndarray
    active: bool


class _Layout:
    """A channel set's kernel codes, bias states, default noise and outcomes of the gate."""

    __slots__ = ("names", "codes", "biases", "std", "_outcomes")

    def __init__(self, names: tuple[str, ...], config: "EstimatorConfig") -> None:
        self.names = names
        self.codes = measurement.channel_codes(names, config.mounting)
        self.biases = np.array([BIAS_OF[n] for n in names], dtype=np.int64)
        self.std = tuple(config.noise.measurement_std(n) for n in names)
        # gate status per channel -> accepted, rejected names and readmitted positions
        self._outcomes: dict[tuple[int, ...], tuple[tuple, tuple, tuple]] = {}

    def outcome(self, status: tuple[int, ...]) -> tuple[tuple, tuple, tuple]:
        """Return the accepted and rejected channels and the readmitted positions of ``status``."""
        found = self._outcomes.get(status)
        if found is None:
            found = self._outcomes[status] = (
                tuple(n for n, k in zip(self.names, status) if k),
                tuple(n for n, k in zip(self.names, status) if not k),
                tuple(i for i, k in enumerate(status) if k == 2))
        return found


class RollEstimator:
    """Kalman filter on the discretised 3-DOF model with bias states.

    Call :meth:`predict` once per IMU sample with the step since the previous one, then
    :meth:`update` with the channels that sample carries.
    """

    def __init__(self, vehicle: VehicleParams, config: EstimatorConfig = EstimatorConfig(),
                 kinematic: bool = False) -> None:
        self.vehicle = vehicle
        #: The vehicle of the roll model: ``vehicle`` with the IMU's body rolling as the frame
        #: plus a configured cab (:meth:`ImuMounting.roll_model`).
        self.roll_vehicle = config.mounting.roll_model(vehicle)
        #: The frame's share of the IMU's body roll, ``G_f / G_b`` of the two vehicles' steady
        #: roll gradients (1 without a cab): :attr:`dynamic_state` is the frame's.
        self.frame_share = 1.0 if self.roll_vehicle is vehicle else (
            steady_roll_gradient(vehicle) / steady_roll_gradient(self.roll_vehicle))
        self.config = config
        self.kinematic = bool(kinematic)
        #: Lowest speed [m/s] this filter propagates at (below it: inactive).
        self.low_speed = (config.standstill_speed if kinematic
                          else KINEMATIC_SPEED_RATIO * config.min_speed)
        self.n = BIAS_GX + 1 if config.use_roll_rate else BIAS_GX
        # IMU stamps jitter by tens of microseconds: steps are binned at 0.1 ms so that a steady
        # rate reuses a handful of cached discrete models (a 100 Hz step is then within 0.5 %).
        self._models = DiscreteModelCache(self._continuous, min_speed=self.low_speed,
                                          dt_resolution=DT_RESOLUTION)
        # rejections in a row of each channel, by its kernel code (measurement.channel_codes)
        self._rejections = np.zeros(len(measurement.CHANNELS), dtype=np.int64)
        self._gate = (float(config.gate_threshold), int(config.max_consecutive_rejections))
        self._imu = (config.mounting.code, float(config.mounting.lever_arm))
        self.x = np.zeros(self.n)
        self.P = np.zeros((self.n, self.n))
        self.active = False
        self.delta = 0.0
        self.model = None
        # (speed, dt) of a discrete model -> its output rows, its roll-moment noise shape
        # (both shared with twins)
        self._rows: dict[tuple[float, float], measurement.OutputRows] = {}
        self._forcings: dict[tuple[float, float], np.ndarray] = {}
        self._layouts: dict[tuple[str, ...], _Layout] = {}
        self._settle = 0.0  # s left of the settling after a (re)start (slow states held)
        self._fresh = False  # motion states at straight ahead: start them from the next sample
        self._learned = False  # whether road bank and biases have been updated (not at start)
        self.reset()
        compiler.warm_up()  # once per process, before the first sample

    # ----------------------------------------------------------------------- model
    def _continuous(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Augmented continuous (A, B, Qc) at ``speed``: model block, bank, random-walk biases."""
        n, noise = self.n, self.config.noise
        a6, b6, q6 = self._model_block(speed)
        a = np.zeros((n, n))
        a[:N_DYNAMIC, :N_DYNAMIC] = a6
        b = np.zeros(n)
        b[:N_DYNAMIC] = b6
        qc = np.zeros((n, n))
        qc[:N_DYNAMIC, :N_DYNAMIC] = q6
        w = 0.0 if self.kinematic else 1.0
        if not self.kinematic:
            a[:4, BANK] = bank_forcing(self.roll_vehicle, speed)
        a[BANK, BANK] = -1.0 / noise.bank_time_constant
        a[BANK, BANK_RATE] = 1.0
        a[BANK_RATE, BANK_RATE] = -1.0 / noise.bank_rate_time_constant
        # Bank and roll are told apart by the roll model only; without it (kinematic model)
        # the bank is held where it was and the roll takes what the sensors show.
        qc[BANK_RATE, BANK_RATE] = (2.0 * w * noise.bank_rate_std ** 2
                                    / noise.bank_rate_time_constant)
        qc[BIAS_AY, BIAS_AY] = noise.accel_bias_psd
        qc[BIAS_GZ, BIAS_GZ] = noise.yaw_gyro_bias_psd
        if n > BIAS_GX:
            qc[BIAS_GX, BIAS_GX] = noise.roll_gyro_bias_psd
        return a, b, qc

    def _model_block(self, speed: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Dynamic-state ``(A, B, Qc)``: the 3-DOF or (``kinematic``) the kinematic model."""
        if self.kinematic:
            return kinematic_model(self.roll_vehicle, speed, self.config.noise)
        return dynamic_model(self.roll_vehicle, speed, self.config.noise)

    # ----------------------------------------------------------------------- life cycle
    def twin(self) -> "RollEstimator":
        """Make a fresh filter of the same vehicle and configuration sharing the discrete models.

        (The cache depends only on the vehicle and the configuration; sharing it spares a
        shadow filter the matrix exponentials the live one already computed.)
        """
        twin = RollEstimator(self.vehicle, self.config, self.kinematic)
        twin._models, twin._forcings, twin._rows = self._models, self._forcings, self._rows
        return twin

    def _initial_variances(self) -> np.ndarray:
        cfg, noise = self.config, self.config.noise
        return np.square(np.r_[
            cfg.initial_std, noise.disturbance_force_std, noise.disturbance_moment_std,
            cfg.initial_bank_std, cfg.initial_bias_std[: self.n - _BIASES]])

    def reset(self, keep_biases: bool = False) -> None:
        """Return to the initial state and covariance, optionally keeping road bank and biases.

        The motion states start from the next IMU sample (:meth:`update`), and, once the filter
        has learnt them, the kept road bank and biases are held for ``restart_settle_time``.
        """
        slow, slow_cov = self.x[_SLOW:].copy(), self.P[_SLOW:, _SLOW:].copy()
        self.x = np.zeros(self.n)
        self.P = np.diag(self._initial_variances())
        self._settle = 0.0
        if keep_biases:
            self.x[_SLOW:], self.P[_SLOW:, _SLOW:] = slow, slow_cov
            if self._learned:  # a restart: hold what was learnt
                self._settling()
        self._fresh = True
        self.active = False
        self.model = None
        self._rejections[:] = 0

    def _settling(self) -> None:
        """Start a settling period: the slow states held for ``restart_settle_time``."""
        self._settle = self.config.restart_settle_time

    def restart(self, forget: Sequence[int] = ()) -> None:
        """Restart the dynamic states in place, keeping road bank and sensor biases.

        ``[beta, r, phi_dot, phi, d_F, d_M]`` return to straight ahead with their initial
        covariance (no correlation with the rest), as do the states ``forget`` (indices); the
        others, learnt over minutes, are kept. The filter stays active.
        """
        self.forget([*range(N_DYNAMIC), *forget])
        self._rejections[:] = 0

    def forget(self, indices: Sequence[int]) -> None:
        """States ``indices`` back to zero with their initial variance, uncorrelated."""
        fresh = np.zeros(self.n, dtype=bool)
        fresh[list(indices)] = True
        self.x[fresh] = 0.0
        self.P[fresh, :] = 0.0
        self.P[:, fresh] = 0.0
        self.P[fresh, fresh] = self._initial_variances()[fresh]

    def snapshot(self) -> FilterState:
        """Copy of the state, covariance and activity (for :meth:`restore` or :meth:`resume`)."""
        return FilterState(self.x.copy(), self.P.copy(), self.active)

    def prior(self) -> FilterState:
        """Return the state, covariance and activity as they are (for :meth:`restore`).

        No copies: :meth:`update` replaces ``x`` and ``P`` and never writes into them.
        """
        return FilterState(self.x, self.P, self.active)

    def restore(self, state: FilterState) -> None:
        """Return to ``state`` of this filter or one of the same layout (model unchanged).

        The state is a running filter's: it is not started afresh from the next sample.
        """
        self.x, self.P, self.active = state.x.copy(), state.P.copy(), state.active
        self._fresh = False
        self._learned = self._learned or state.active

    def resume(self, state: FilterState) -> None:
        """Continue, active, from ``state`` of a filter built for another vehicle.

        The means are kept; the model-dependent states (side slip, yaw and roll, tyre-force
        disturbances) restart with the initial covariance around them, road bank and sensor
        biases keep their learned covariance.
        """
        self.reset()
        self.x[:] = state.x
        self.P[N_DYNAMIC:, N_DYNAMIC:] = state.P[N_DYNAMIC:, N_DYNAMIC:]
        self._settle, self._fresh = 0.0, False
        self.active = True

    def deactivate(self) -> None:
        """Stop estimating (stale inputs) until :meth:`predict` starts the filter again."""
        self.active = False

    def predict(self, dt: float, speed: float, delta: float) -> bool:
        """Propagate over ``dt`` [s] at ``speed`` [m/s] with steer ``delta`` [rad] held.

        Returns whether the estimate is active (False below :attr:`low_speed`: standstill
        for the kinematic filter, half of ``min_speed`` for the 3-DOF one).
        """
        if not (math.isfinite(dt) and dt > 0 and math.isfinite(speed) and math.isfinite(delta)):
            raise ValueError(f"predict needs finite dt > 0, speed and delta; got dt={dt}, "
                             f"speed={speed}, delta={delta}")
        cfg = self.config
        if not self.active:
            if speed < self.low_speed + cfg.speed_hysteresis:
                return False
            self.reset(keep_biases=True)
            self.active = True
        try:
            self.model = self._models.get(speed, dt)
        except LowSpeedError:
            self.active = False
            self.model = None
            return False
        self.delta = float(delta)
        self._settle -= dt
        self.x, self.P = kalman.predict(self.x, self.P, self.model.F, self.model.Q,
                                        self.model.G, self.delta)
        return True

    def add_roll_moment_noise(self, psd: float, dt: float) -> None:
        """Add white roll-moment noise of PSD ``psd`` [(N m)² s] over the last step ``dt`` [s].

        Process noise beyond the configured ``filter.roll_moment_psd`` (the uncertain roll
        moment arm of the load estimation, :func:`roll_moment_noise_psd`), through the mass
        matrix like the configured one, discretised by the trapezoidal rule
        ``dt/2 (g g' + F g g' F')`` with ``g`` the roll-moment column of ``M^-1``.
        """
        if not psd > 0.0 or self.model is None:
            return
        key = (self.model.speed, self.model.dt)
        shape = self._forcings.get(key)
        if shape is None:
            if len(self._forcings) >= self._models.max_entries:
                self._forcings.clear()
            g = np.zeros(self.n)
            g[:4] = roll_forcing(self.roll_vehicle, self.model.speed)
            fg = self.model.F @ g
            shape = self._forcings[key] = np.outer(g, g) + np.outer(fg, fg)
        self.P += (0.5 * psd * dt) * shape

    def specific_force(self) -> float:
        """Return ``a_y + g phi`` [m/s²] of the estimate (what the roll moment acts on)."""
        return self._ay(self._output_rows()) + GRAVITY * float(self.x[PHI])

    def _output_rows(self) -> measurement.OutputRows:
        """Output rows of the current model (cached by its speed bin and step)."""
        m = self.model
        key = (m.speed, m.dt)
        rows = self._rows.get(key)
        if rows is None:
            if len(self._rows) >= self._models.max_entries:
                self._rows.clear()
            rows = self._rows[key] = measurement.OutputRows.from_model(m.A, m.B, m.speed)
        return rows

    def expected(self, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Predicted channels (biases included) and their Jacobian over the full state."""
        layout = self._layout(tuple(names))
        y, h, _ = self._innovation(layout, np.r_[np.zeros(len(layout.names)), layout.std])
        return -y, h

    def _innovation(self, layout: "_Layout", measured: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Innovation, Jacobian and noise variances of ``measured`` (values, then std)."""
        rows = self._output_rows()
        return imu.innovation(layout.codes, layout.biases, *self._imu, GRAVITY, self.x,
                              self.delta, rows.stacked, rows.feeds, BANK, measured)

    def _layout(self, key: tuple[str, ...]) -> "_Layout":
        """Return the layout of the channels this filter uses of a sample's ``key`` (cached)."""
        layout = self._layouts.get(key)
        if layout is None:
            names = tuple(k for k in key if k != "roll_rate" or self.config.use_roll_rate)
            layout = self._layouts[key] = _Layout(names, self.config)
        return layout

    def take_over(self, other: "RollEstimator") -> None:
        """Continue from the state and covariance of ``other`` (same layout).

        Used at a switch between the 3-DOF and the kinematic filter, and when a rebuilt shadow
        filter (:class:`roll_predictor.adaptation.Rebuild`) replaces the live one.
        """
        self.x, self.P = other.x.copy(), other.P.copy()
        self._settle, self._fresh = other._settle, other._fresh
        self._learned = other._learned

    def standstill_update(self, dt: float, z: Mapping[str, float],
                          std: Mapping[str, float] | None = None) -> int:
        """At rest the gyros read their biases: update b_gz (and b_gx) from the gyro channels.

        For use while inactive at standstill (the truck does not yaw or roll, so
        ``yaw_rate = b_gz`` and ``roll_rate = b_gx``); the bias random walks are propagated
        over ``dt`` [s] first, and a channel whose normalised innovation fails the gate (the
        truck does move) is skipped. The accelerometer bias is not touched: at rest it cannot
        be told from the roll of a parking place. Returns the number of channels used.
        """
        noise, std = self.config.noise, std or {}
        used = 0
        for name, idx, psd in (("yaw_rate", BIAS_GZ, noise.yaw_gyro_bias_psd),
                               ("roll_rate", BIAS_GX, noise.roll_gyro_bias_psd)):
            if name not in z or idx >= self.n:
                continue
            self.P[idx, idx] += psd * dt
            s = self.P[idx, idx] + std.get(name, noise.measurement_std(name)) ** 2
            y = z[name] - self.x[idx]
            if 0.0 < self.config.gate_threshold < y * y / s:
                continue
            k = self.P[:, idx] / s
            self.x = self.x + k * y
            self.P = self.P - np.outer(k, self.P[idx])
            used += 1
        return used

    def update(self, z: Mapping[str, float], std: Mapping[str, float] | None = None
               ) -> UpdateReport:
        """Update with IMU channels ``{name: value}`` (see :data:`measurement.CHANNELS`).

        ``std`` optionally overrides the per-sample standard deviation of a channel (from the
        message covariance). Non-finite values must be filtered out by the caller.
        """
        key = tuple(z)
        layout = self._layouts.get(key) or self._layout(key)
        names = layout.names
        if not self.active or self.model is None or not names:
            return UpdateReport((), names, math.nan, 0)
        if self._fresh:
            self._start_from(z)
        y, h, var = self._innovation(layout, np.array(
            [*map(z.__getitem__, names), *(map(std.get, names, layout.std) if std
                                           else layout.std)], dtype=float))
        counts = self._rejections[layout.codes]
        x, p, status, channel_nis, nis = kalman.gated_update(
            self.x, self.P, h, y, var, *self._gate, counts,
            _SLOW if self._settle > 0.0 else self.n)
        self._rejections[layout.codes] = counts
        accepted, rejected, readmitted = layout.outcome(tuple(status.tolist()))
        if not accepted:
            return UpdateReport((), rejected, math.nan, 0)
        self.x, self.P = x, p
        self._learned = True
        return UpdateReport(accepted, rejected, nis, len(accepted),
                            tuple((names[i], float(channel_nis[i])) for i in readmitted))

    def _start_from(self, z: Mapping[str, float]) -> None:
        """Start the motion states of a fresh filter from the yaw gyro of sample ``z``.

        Yaw rate: the gyro less its bias; side slip and roll at the model's steady-state
        ratios to it (the kinematic model: side slip ``l_r r / V``, roll left to the
        measurements), their variances widened by the squared step from straight ahead.
        Only when that yaw rate is beyond three standard deviations of gyro noise and bias (a
        turn): nearer straight ahead, and without a yaw-rate channel, the state stays there.
        """
        self._fresh = False
        if "yaw_rate" not in z:
            return
        self.x, self.P = self.x.copy(), self.P.copy()  # an update never writes the prior
        r = z["yaw_rate"] - self.x[BIAS_GZ]
        noise = self.config.noise.yaw_rate_std
        if abs(r) <= 3.0 * math.sqrt(noise * noise + self.P[BIAS_GZ, BIAS_GZ]):
            return  # not told from straight ahead by the gyro: the update copes
        speed = self.model.speed
        if self.kinematic:
            beta, phi = self.vehicle.cg_to_rear_axle / speed, 0.0
        else:
            gains = steady_state(self.roll_vehicle, speed)
            beta = gains.sideslip_gain / gains.yaw_rate_gain
            phi = gains.roll_gain / gains.yaw_rate_gain
        self.x[[BETA, R, PHI]] = beta * r, r, phi * r
        # The truck need not be in a steady turn: the initial variance is widened by the step.
        self.P[BETA, BETA] += (beta * r) ** 2
        self.P[PHI, PHI] += (phi * r) ** 2

    # ----------------------------------------------------------------------- outputs
    @property
    def state(self) -> np.ndarray:
        """Model state ``[beta, r, phi_dot, phi]`` (a copy)."""
        return self.x[:4].copy()

    @property
    def covariance(self) -> np.ndarray:
        """Covariance of the model state (4x4 copy)."""
        return self.P[:4, :4].copy()

    @property
    def bank(self) -> tuple[float, float, float]:
        """Road bank theta [rad], its variance and its covariance with the roll phi [rad²]."""
        return float(self.x[BANK]), float(self.P[BANK, BANK]), float(self.P[PHI, BANK])

    @property
    def accel_bias(self) -> float:
        """The lateral accelerometer bias state b_ay [m/s²]."""
        return float(self.x[BIAS_AY])

    @property
    def dynamic_state(self) -> tuple[np.ndarray, np.ndarray]:
        """``[beta, r, phi_dot, phi, d_F, d_M]`` of the frame and its 6x6 covariance (copies).

        The vehicle's own model (load transfer, horizon) rolls with the frame: with a cab in
        the roll model the filter's roll and roll rate are the IMU's body's, so they are scaled
        by :attr:`frame_share` (the quasi-static split of frame and cab).
        """
        x, p = self.x[:N_DYNAMIC].copy(), self.P[:N_DYNAMIC, :N_DYNAMIC].copy()
        if self.frame_share != 1.0:
            scale = np.ones(N_DYNAMIC)
            scale[[PHI_DOT, PHI]] = self.frame_share
            x *= scale
            p *= np.outer(scale, scale)
        return x, p

    def lateral_acceleration(self) -> tuple[float, float]:
        """Estimated a_y [m/s²] at the roll axis and its variance, from the current model."""
        if self.model is None:
            return math.nan, math.nan
        rows = self._output_rows()
        return self._ay(rows), float(rows.ay.dot(self.P).dot(rows.ay))

    def _ay(self, rows: measurement.OutputRows) -> float:
        """a_y [m/s²] of the current state and steer (``rows`` of the current model)."""
        return float(rows.ay.dot(self.x)) + rows.ay_feed * self.delta  # .dot: no ufunc

