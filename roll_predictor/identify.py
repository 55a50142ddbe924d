"""Identify a truck's model parameters from recorded steering, IMU and speed (no rclpy).

What the sensors can identify, with the rest fixed from a preset or given values:

* front and rear cornering stiffness from the yaw-rate and lateral-acceleration response to
  steering;
* roll stiffness, roll damping and the roll moment arm from the roll response (roll-rate gyro,
  and the lateral specific force through its ``g sin(phi)`` term);
* from a standstill segment, the lateral accelerometer offset / IMU mounting roll (one number
  seen two ways: they cannot be told apart from each other, nor from road bank) and the gyro
  offsets.

Method: output-error least squares on the exact ZOH discretisation of the 3-DOF model
(:mod:`.model`, :mod:`.discrete`), per speed bin because of the model's ``1/V`` terms, with the
IMU channels predicted by the mounting model of :mod:`.measurement` linearised at the
straight-ahead state (exact to first order in ``phi``: the neglected ``1 - cos(phi)`` terms are
below 0.002 m/s² at 2.5 deg of roll and 1.5 m/s²). The response is linear in the steering
offset, the sensor biases and each segment's initial state, so these nuisance parameters are
solved by linear least squares inside every residual evaluation (variable projection) and only
the vehicle parameters go to :func:`scipy.optimize.least_squares`, as log-multipliers of their
base values. Channels are weighted by the inverse residual RMS of a first pass.

Two terms beyond the constant-speed 3-DOF model are kept in the fit, because on a truck with
near-neutral steer they dominate the yaw error of ordinary driving (13 % RMS on the loaded
Table 1 truck on the truth plant with linear tyres, 0.5 % without them): the kinematic
``m V' beta`` of the lateral equation and the longitudinal load transfer, which moves axle load
and so cornering stiffness between the axles while braking or accelerating (``eta``, a nuisance
parameter [m], fitted alongside; see :func:`continuous_batch`). ``V'`` comes from the smoothed
speed signal.

Segments: runs with the measured speed at least ``min_speed`` for ``min_segment`` seconds; a
segment enters the fit only if its excitation (standard deviation of ``V gyro_z``, a lateral
acceleration proxy [m/s²]) reaches ``min_excitation``. 95 % intervals come from the Jacobian at
the optimum (Gauss-Newton covariance scaled by the residual variance and by the residuals'
integrated autocorrelation time, since model error makes them coloured). A parameter is declared
unidentifiable, and left at its base value, when the data lack excitation, when its relative
95 % half-width exceeds ``max_relative_ci`` or when it ends at a search bound; the worst one is
fixed and the rest refitted until every remaining parameter is identifiable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.linalg import expm
from scipy.optimize import least_squares

from . import measurement
from .measurement import ImuMounting
from .model import BETA, input_vector, mass_matrix, stiffness_matrix
from .vehicle import (
    DEFAULT_FIT,
    FIELD_NAMES,
    FIELD_SPECS,
    FITTABLE,
    GRAVITY,
    VehicleParams,
    from_overrides,
)

#: IMU field measuring each model channel.
IMU_FIELD = {"yaw_rate": "gyro_z", "roll_rate": "gyro_x", "lateral_accel": "acc_y"}
#: A priori standard deviation of one sample per channel (first-pass weights).
_PRIOR_STD = {"yaw_rate": 0.003, "roll_rate": 0.003, "lateral_accel": 0.08}
#: Two-sided 95 % quantile of the normal distribution.
Z95 = 1.959963984540054
#: Columns of the simulated response: steering, steering offset, 4 initial-state components.
_N_COLUMNS = 6
_PENALTY = 1.0e3


@dataclass(frozen=True)
class IdentifyConfig:
    """Settings of :func:`identify` (SI units).

    Attributes:
        fit: vehicle parameters to fit (each must be positive); the rest stay at the base.
        mounting: IMU mounting model (what gyro_z, gyro_x and acc_y mean in state terms).
        rate: rate of the fit grid [Hz]; IMU channels are interpolated onto it.
        min_speed: segments need a measured speed of at least this [m/s].
        min_segment: shortest usable segment [s].
        max_gap: a gap in the IMU stamps longer than this [s] ends a segment.
        min_excitation: a segment enters the fit only if std(V gyro_z) reaches this [m/s²].
        max_relative_ci: unidentifiable when the 95 % half-width exceeds this fraction.
        bounds: search range of every fitted parameter, as multiples of its base value.
        speed_resolution: speed bin width of the discretised models [m/s].
        standstill_speed: below this speed [m/s] the vehicle counts as at rest.
        min_standstill: shortest standstill segment [s].
        autocorrelation_lag: longest lag [s] of the residual autocorrelation correction.
        accel_smoothing: moving-average window [s] of the speed before differentiating it.
        load_transfer_height: search range [m] of the nuisance ``eta`` (see
            :func:`continuous_batch`).
        turn_min_speed: quasi-steady turns for the roll gradient need this speed [m/s].
        turn_smoothing: moving-average window [s] of the roll-gradient signals.
        turn_max_jerk: quasi-steady: ``|d(V gyro_z)/dt|`` at most this [m/s³].
        turn_min_excitation: the roll gradient needs std(V gyro_z) over the quasi-steady
            samples of at least this [m/s²] ...
        turn_min_duration: ... and at least this many seconds of them [s].
    """

    fit: tuple[str, ...] = DEFAULT_FIT
    mounting: ImuMounting = ImuMounting()
    rate: float = 50.0
    min_speed: float = 8.0
    min_segment: float = 5.0
    max_gap: float = 0.5
    min_excitation: float = 0.2
    max_relative_ci: float = 0.5
    bounds: tuple[float, float] = (0.2, 5.0)
    speed_resolution: float = 0.1
    standstill_speed: float = 0.3
    min_standstill: float = 2.0
    autocorrelation_lag: float = 2.0
    accel_smoothing: float = 0.5
    load_transfer_height: tuple[float, float] = (0.0, 4.0)
    turn_min_speed: float = 1.0
    turn_smoothing: float = 1.0
    turn_max_jerk: float = 0.3
    turn_min_excitation: float = 0.3
    turn_min_duration: float = 3.0

    def __post_init__(self) -> None:
        """Validate; ``ValueError`` names the setting."""
        unknown = [n for n in self.fit if n not in FITTABLE]
        if unknown:
            raise ValueError(f"identify.fit: cannot fit {unknown}; choose among "
                             f"{list(FITTABLE)}")
        for name in ("rate", "min_speed", "min_segment", "max_gap", "max_relative_ci",
                     "speed_resolution", "min_standstill", "autocorrelation_lag",
                     "accel_smoothing", "turn_min_speed", "turn_smoothing", "turn_max_jerk",
                     "turn_min_excitation", "turn_min_duration"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"identify.{name} = {value} must be finite and > 0")
        if not 0.0 < self.bounds[0] < 1.0 < self.bounds[1]:
            raise ValueError(f"identify.bounds = {self.bounds} must bracket 1")

    @property
    def channels(self) -> tuple[str, ...]:
        """Model channels used: yaw rate, lateral specific force and (if any) roll rate."""
        names = ("yaw_rate", "lateral_accel")
        return names + (("roll_rate",) if self.mounting.has_roll_rate else ())


# ----------------------------------------------------------------------------- recordings


@dataclass(frozen=True)
class Recording:
    """Sensor samples of one run, each group with its own time base ``t`` [s].

    ``imu``: ``gyro_x``, ``gyro_z`` [rad/s], ``acc_y``, ``acc_z`` [m/s²] in the vehicle frame;
    ``steering``: ``angle`` (front road-wheel angle [rad]); ``speed``: ``speed`` [m/s].
    """

    name: str
    imu: Mapping[str, np.ndarray]
    steering: Mapping[str, np.ndarray]
    speed: Mapping[str, np.ndarray]


def as_recording(source: Any, name: str = "run") -> Recording:
    """Make a :class:`Recording` of a SimulationResult-like object or mapping.

    Accepts anything with ``imu``, ``steering`` and ``speed_sensor`` (or ``speed``) groups,
    as attributes (:class:`roll_predictor.plant.SimulationResult`) or keys (the dictionary of
    :func:`roll_predictor.plant.read_csv`).
    """
    if isinstance(source, Recording):
        return source

    def group(*keys: str) -> Mapping[str, np.ndarray]:
        for key in keys:
            value = source.get(key) if isinstance(source, Mapping) else getattr(source, key,
                                                                                 None)
            if value is not None:
                return {k: np.asarray(v, dtype=float) for k, v in value.items()}
        raise ValueError(f"{name}: no {keys[0]!r} samples")

    rec = Recording(name, group("imu"), group("steering"), group("speed_sensor", "speed"))
    for grp, keys in ((rec.imu, ("t", "gyro_x", "gyro_z", "acc_y", "acc_z")),
                      (rec.steering, ("t", "angle")), (rec.speed, ("t", "speed"))):
        missing = [k for k in keys if k not in grp]
        if missing or len(grp["t"]) < 2:
            raise ValueError(f"{name}: sensor group lacks {missing or 'samples'}")
    return rec


def _recording_from_events(events: Any, name: str, rotation: np.ndarray,
                           steering_offset: float, steering_ratio: float) -> Recording:
    """Collect ``(t, input, value)`` events (as the pipeline takes them) into a recording."""
    imu: list[np.ndarray] = []
    steer: list[tuple[float, float]] = []
    speed: list[tuple[float, float]] = []
    for t, kind, value in events:
        if kind == "imu":
            omega, acc = rotation @ value[0], rotation @ value[1]
            imu.append(np.r_[t, omega[0], omega[2], acc[1], acc[2]])
        elif kind == "steering":
            steer.append((t, (value - steering_offset) / steering_ratio))
        else:
            speed.append((t, value))
    if not imu or not steer or not speed:
        raise ValueError(f"{name}: needs IMU, steering and speed samples")
    table = np.array(sorted(imu, key=lambda row: row[0]))
    st, sp = np.array(sorted(steer)), np.array(sorted(speed))
    return Recording(name, dict(zip(("t", "gyro_x", "gyro_z", "acc_y", "acc_z"), table.T)),
                     {"t": st[:, 0], "angle": st[:, 1]}, {"t": sp[:, 0], "speed": sp[:, 1]})


def load_recording(path: str | Path, parameters: Sequence[str | Path] = ()) -> Recording:
    """Read a plant CSV directory (:func:`roll_predictor.plant.write_csv`) or a rosbag2.

    Bags are read through :mod:`roll_predictor.bag` with the node's topics, steering
    conversion (``steering.offset``, ``steering.ratio``) and ``imu.rotation`` from the ROS
    params YAML files ``parameters`` (node defaults otherwise), so the samples are what the
    node's filter would see.
    """
    path = Path(path)
    if (path / "imu.csv").is_file():
        from .plant import read_csv

        return as_recording(read_csv(path), str(path))
    from .bag.fast import samples
    from .bag.plan import load_parameters, make_plan
    from .pipeline import rotation_matrix

    plan = make_plan(path, load_parameters(list(parameters)))
    inputs = plan.configs.inputs
    rotation = rotation_matrix(*inputs.imu_rotation)
    return _recording_from_events(samples(plan, rotation), str(path), rotation,
                                  inputs.steering_offset, inputs.steering_ratio)


@dataclass(frozen=True)
class Segment:
    """One time span of a recording.

    Attributes:
        recording: index of the recording.
        start, stop: span [s].
        excitation: std of ``V gyro_z`` [m/s²] (lateral acceleration proxy; nan at rest).
        used: whether it entered the fit.
    """

    recording: int
    start: float
    stop: float
    excitation: float
    used: bool

    @property
    def duration(self) -> float:
        """Length [s]."""
        return self.stop - self.start


def _runs(t: np.ndarray, mask: np.ndarray, max_gap: float, min_duration: float
          ) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1)`` where ``mask`` holds without gaps, at least ``min_duration``."""
    breaks = np.flatnonzero(~mask | np.r_[False, np.diff(t) > max_gap])
    edges = np.r_[-1, breaks, len(t)]
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        i0, i1 = a + 1, b
        if i0 < len(t) and mask[i0] and i1 - i0 >= 2 and t[i1 - 1] - t[i0] >= min_duration:
            out.append((int(i0), int(i1)))
    return out


def _speed_at(rec: Recording, t: np.ndarray) -> np.ndarray:
    return np.interp(t, rec.speed["t"], rec.speed["speed"])


def find_segments(rec: Recording, index: int, config: IdentifyConfig) -> list[Segment]:
    """Driving segments of sufficient speed, with their excitation and whether they are used."""
    t = rec.imu["t"]
    covered = ((t >= max(rec.steering["t"][0], rec.speed["t"][0]))
               & (t <= min(rec.steering["t"][-1], rec.speed["t"][-1])))
    speed = _speed_at(rec, t)
    out = []
    for i0, i1 in _runs(t, covered & (speed >= config.min_speed), config.max_gap,
                        config.min_segment):
        excitation = float(np.std(speed[i0:i1] * rec.imu["gyro_z"][i0:i1]))
        out.append(Segment(index, float(t[i0]), float(t[i1 - 1]), excitation,
                           excitation >= config.min_excitation))
    return out


# ----------------------------------------------------------------------------- standstill


@dataclass(frozen=True)
class StandstillEstimate:
    """IMU offsets from one standstill segment (speed below ``standstill_speed``).

    At rest ``acc_y = g sin(mount_roll + bank + static roll) + offset``: the lateral offset
    [m/s²] (if the mount is level) and the mounting roll [rad] (if there is no offset) are one
    measurement read two ways, and both include the road bank. Gyro offsets [rad/s] are the
    mean rates at rest.
    """

    recording: int
    start: float
    stop: float
    acc_y_offset: float
    mount_roll: float
    gyro_x_offset: float
    gyro_z_offset: float
    samples: int


def standstill_offsets(rec: Recording, index: int, config: IdentifyConfig
                       ) -> list[StandstillEstimate]:
    """Estimate the IMU offsets in every standstill segment of ``rec``."""
    t = rec.imu["t"]
    inside = (t >= rec.speed["t"][0]) & (t <= rec.speed["t"][-1])
    still = inside & (np.abs(_speed_at(rec, t)) <= config.standstill_speed)
    out = []
    for i0, i1 in _runs(t, still, config.max_gap, config.min_standstill):
        mean = {k: float(np.mean(rec.imu[k][i0:i1])) for k in ("acc_y", "acc_z", "gyro_x",
                                                                "gyro_z")}
        out.append(StandstillEstimate(
            index, float(t[i0]), float(t[i1 - 1]), acc_y_offset=mean["acc_y"],
            mount_roll=math.atan2(mean["acc_y"], mean["acc_z"]),
            gyro_x_offset=mean["gyro_x"], gyro_z_offset=mean["gyro_z"], samples=i1 - i0))
    return out


# ----------------------------------------------------------------------------- roll gradient


@dataclass(frozen=True)
class RollGradientFit:
    """Steady-state roll gradient ``k = phi / a_y`` [rad/(m/s²)] from quasi-steady turns.

    No tyre model and no speed limit: in a quasi-steady turn ``a_y = V r`` (constant side
    slip) and an IMU on the sprung mass measures ``acc_y = a_y + g phi + offset``, so
    ``acc_y - V gyro_z = g k V gyro_z + offset`` is a straight line through the turns and the
    straights between them (one offset per recording: accelerometer offset and mean road bank).
    The roll-rate gyro, integrated over each moving run, gives an independent value
    (``phi = k V gyro_z + phi_0 + drift t`` per run). A cab-mounted IMU sees cab and frame
    roll together, and so does this gradient (what the filter needs for such an IMU).

    Attributes:
        value, std: the accelerometer estimate and its standard deviation [rad/(m/s²)] (residual
            variance and autocorrelation included); nan when not fitted.
        gyro_value, gyro_std: the roll-rate-gyro estimate (nan without a roll-rate channel).
        duration: quasi-steady samples used [s]; ``excitation``: their std(V gyro_z) [m/s²];
            ``max_ay``: their largest |V gyro_z| [m/s²]; ``speeds``: their speed range [m/s].
        reason: why it is not identifiable (empty when it is).
        applied_to: the vehicle field it set (empty if none).
    """

    value: float
    std: float
    gyro_value: float
    gyro_std: float
    duration: float
    excitation: float
    max_ay: float
    speeds: tuple[float, float]
    reason: str
    applied_to: str = ""

    @property
    def identifiable(self) -> bool:
        """Whether the data determine the roll gradient."""
        return not self.reason

    def lines(self, model_gradient: float) -> list[str]:
        """Report lines; ``model_gradient`` is the identified vehicle's gradient [rad/(m/s²)]."""
        deg = math.degrees
        head = (f"roll gradient from quasi-steady turns ({self.duration:.1f} s, "
                f"{self.speeds[0]:.1f}-{self.speeds[1]:.1f} m/s, |a_y| <= {self.max_ay:.2f}, "
                f"std {self.excitation:.2f} m/s^2):")
        if not self.identifiable:
            return [head, f"  not fitted: {self.reason}"]
        out = [head, f"  accelerometer {deg(self.value):.3f} +- {deg(Z95 * self.std):.3f} "
                     f"deg/(m/s^2) (95 %)"]
        if math.isfinite(self.gyro_value):
            out.append(f"  roll-rate gyro {deg(self.gyro_value):.3f} +- "
                       f"{deg(Z95 * self.gyro_std):.3f} deg/(m/s^2) (check)")
        where = (f"set {self.applied_to}" if self.applied_to
                 else "not applied (fit neither roll_stiffness nor roll_moment_arm, or the "
                      "3-DOF fit identified them)")
        out.append(f"  {where}; the vehicle's gradient m_s h_s/(K_phi - m_s g h_s) is "
                   f"{deg(model_gradient):.3f} deg/(m/s^2)")
        return out


def _turn_rows(rec: Recording, offsets: Sequence[StandstillEstimate], config: IdentifyConfig
               ) -> list[dict[str, np.ndarray]]:
    """Per moving run of ``rec``: quasi-steady ``a = V gyro_z``, ``acc_y - a``, integrated roll."""
    t = rec.imu["t"]
    inside = (t >= rec.speed["t"][0]) & (t <= rec.speed["t"][-1])
    speed = _speed_at(rec, t)
    gz0 = float(np.mean([s.gyro_z_offset for s in offsets])) if offsets else 0.0
    gx0 = float(np.mean([s.gyro_x_offset for s in offsets])) if offsets else 0.0
    runs = []
    for i0, i1 in _runs(t, inside & (speed >= config.turn_min_speed), config.max_gap,
                        config.turn_min_duration):
        tt = t[i0:i1]
        a = moving_average(tt, speed[i0:i1] * (rec.imu["gyro_z"][i0:i1] - gz0),
                           config.turn_smoothing)
        y = moving_average(tt, rec.imu["acc_y"][i0:i1], config.turn_smoothing) - a
        rate = rec.imu["gyro_x"][i0:i1] - gx0
        roll = np.r_[0.0, np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(tt))]
        steady = np.abs(np.gradient(a, tt)) <= config.turn_max_jerk
        runs.append({"t": tt[steady] - tt[0], "a": a[steady], "y": y[steady],
                     "roll": moving_average(tt, roll, config.turn_smoothing)[steady],
                     "speed": speed[i0:i1][steady], "dt": np.full(steady.sum(),
                                                                  float(np.median(np.diff(tt))))})
    return runs


def _line_fit(y: np.ndarray, x: np.ndarray, max_lag: int) -> tuple[float, float]:
    """Least-squares slope of column 0 of ``x`` and its std (coloured residuals allowed)."""
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    resid = y - x @ coef
    dof = max(len(y) - x.shape[1], 1)
    cov = np.linalg.pinv(x.T @ x) * float(resid @ resid) / dof
    tau = autocorrelation_time(resid, max_lag)
    return float(coef[0]), float(math.sqrt(max(cov[0, 0] * tau, 0.0)))


def fit_roll_gradient(recs: Sequence[Recording], standstill: Sequence[StandstillEstimate],
                      config: IdentifyConfig) -> RollGradientFit:
    """Fit the roll gradient from the quasi-steady parts of every moving run (class doc)."""
    runs = [(i, run) for i, rec in enumerate(recs)
            for run in _turn_rows(rec, [s for s in standstill if s.recording == i], config)]
    runs = [(i, run) for i, run in runs if run["a"].size >= 2]
    if not runs:
        return RollGradientFit(math.nan, math.nan, math.nan, math.nan, 0.0, math.nan, math.nan,
                               (math.nan, math.nan),
                               f"no moving run of >= {config.turn_min_duration:g} s at >= "
                               f"{config.turn_min_speed:g} m/s")
    a = np.concatenate([run["a"] for _, run in runs])
    speed = np.concatenate([run["speed"] for _, run in runs])
    duration = float(sum(run["dt"].sum() for _, run in runs))
    excitation = float(np.std(a))
    dt = float(np.median(np.concatenate([run["dt"] for _, run in runs])))
    lag = max(1, int(5.0 * config.turn_smoothing / dt))
    rec_ids = sorted({i for i, _ in runs})
    offsets = np.column_stack([np.concatenate([np.full(run["a"].size, float(i == j))
                                               for i, run in runs]) for j in rec_ids])
    slope, slope_std = _line_fit(np.concatenate([run["y"] for _, run in runs]),
                                 np.column_stack([a, offsets]), lag)
    value, std = slope / GRAVITY, slope_std / GRAVITY
    gyro_value = gyro_std = math.nan
    if config.mounting.has_roll_rate:
        per_run = [np.concatenate([np.c_[np.ones(r["a"].size), r["t"]] if k == m
                                   else np.zeros((r["a"].size, 2))
                                   for m, (_, r) in enumerate(runs)]) for k in range(len(runs))]
        gyro_value, gyro_std = _line_fit(np.concatenate([run["roll"] for _, run in runs]),
                                         np.column_stack([a, *per_run]), lag)
    reason = ""
    if duration < config.turn_min_duration or excitation < config.turn_min_excitation:
        reason = (f"too little quasi-steady turning: {duration:.1f} s with std(V gyro_z) "
                  f"{excitation:.2f} m/s^2 (needs >= {config.turn_min_duration:g} s and "
                  f">= {config.turn_min_excitation:g} m/s^2, |d(V gyro_z)/dt| <= "
                  f"{config.turn_max_jerk:g} m/s^3)")
    elif not value > 0.0 or Z95 * std > config.max_relative_ci * value:
        reason = (f"95 % interval +-{100 * Z95 * std / abs(value):.0f} % is wider than "
                  f"+-{100 * config.max_relative_ci:.0f} % (or the slope is not positive)")
    return RollGradientFit(value, std, gyro_value, gyro_std, duration, excitation,
                           float(np.max(np.abs(a))), (float(speed.min()), float(speed.max())),
                           reason)


def _apply_roll_gradient(result: "IdentificationResult", fit: RollGradientFit,
                         config: IdentifyConfig) -> None:
    """Set roll_stiffness (else roll_moment_arm) from the gradient where the 3-DOF fit did not.

    ``k = m_s h_s / (K_phi - m_s g h_s)`` fixes one of the two given the other.
    """
    result.roll_gradient = fit
    if not fit.identifiable:
        return
    todo = {p.name: i for i, p in enumerate(result.parameters) if not p.identifiable}
    name = next((n for n in ("roll_stiffness", "roll_moment_arm") if n in todo), None)
    if name is None:
        return
    v = result.vehicle
    ks = [fit.value - Z95 * fit.std, fit.value, fit.value + Z95 * fit.std]
    if name == "roll_stiffness":
        values = [v.sprung_mass * v.roll_moment_arm * (1.0 / k + GRAVITY) if k > 0 else math.inf
                  for k in ks]
    else:
        values = [v.roll_stiffness / (v.sprung_mass * (1.0 / k + GRAVITY)) if k > 0 else 0.0
                  for k in ks]
    lower, value, upper = sorted(values)[0], values[1], sorted(values)[2]
    old = result.parameters[todo[name]]
    result.parameters[todo[name]] = replace(old, value=value, lower=lower, upper=upper,
                                            identifiable=True, reason="")
    result.vehicle = v.with_values(**{name: value})
    result.roll_gradient = replace(fit, applied_to=name)
    other = "roll_moment_arm" if name == "roll_stiffness" else "roll_stiffness"
    if other in todo:
        p = result.parameters[todo[other]]
        result.parameters[todo[other]] = replace(
            p, reason=f"{p.reason}; quasi-steady turns fix only the roll gradient, which set "
                      f"{name}")


# ----------------------------------------------------------------------------- fit data


@dataclass(frozen=True)
class _FitSegment:
    """A segment resampled on the uniform fit grid (step ``dt``)."""

    segment: Segment
    t: np.ndarray          # (N,) grid times [s]
    z: np.ndarray          # (N, n_ch) measured channels
    steer: np.ndarray      # (N,) road-wheel angle at the grid times [rad]
    steer_mid: np.ndarray  # (N,) road-wheel angle held over each step [rad]
    speed_mid: np.ndarray  # (N,) speed over each step [m/s]
    accel_mid: np.ndarray  # (N,) forward acceleration dV/dt over each step [m/s²]
    dt: float


def _resample(rec: Recording, seg: Segment, config: IdentifyConfig) -> _FitSegment:
    dt = 1.0 / config.rate
    t = seg.start + dt * np.arange(int((seg.stop - seg.start) / dt) + 1)
    mid = t + 0.5 * dt
    z = np.column_stack([np.interp(t, rec.imu["t"], rec.imu[IMU_FIELD[c]])
                         for c in config.channels])
    steer = rec.steering
    return _FitSegment(seg, t, z, np.interp(t, steer["t"], steer["angle"]),
                       np.interp(mid, steer["t"], steer["angle"]), _speed_at(rec, mid),
                       forward_acceleration(rec, mid, config.accel_smoothing), dt)


def forward_acceleration(rec: Recording, t: np.ndarray, window: float) -> np.ndarray:
    """Return the forward acceleration dV/dt [m/s²] at ``t`` from the speed sensor.

    The speed is smoothed over ``window`` [s] first.

    Moving average, then central differences.
    """
    ts = rec.speed["t"]
    return np.interp(t, ts, np.gradient(moving_average(ts, rec.speed["speed"], window), ts))


def moving_average(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of ``x`` sampled at ``t`` over ``window`` [s] (ends held)."""
    n = max(1, int(round(window / max(float(np.median(np.diff(t))), 1e-6))))
    kernel = np.ones(n) / n
    pad = np.r_[np.full(n // 2, x[0]), x, np.full(n - 1 - n // 2, x[-1])]
    return np.convolve(pad, kernel, mode="valid")


# ----------------------------------------------------------------------------- simulation


def _load_shifted(vehicle: VehicleParams) -> VehicleParams:
    """Vehicle with the axle stiffnesses at unit ``eta a_x`` (see :func:`continuous_batch`)."""
    return replace(
        vehicle,
        front_cornering_stiffness=vehicle.front_cornering_stiffness * (
            1.0 - 1.0 / (GRAVITY * vehicle.cg_to_rear_axle)),
        rear_cornering_stiffness=vehicle.rear_cornering_stiffness * (
            1.0 + 1.0 / (GRAVITY * vehicle.cg_to_front_axle)))


def continuous_batch(vehicle: VehicleParams, speeds: np.ndarray) -> tuple[np.ndarray, ...]:
    """Continuous model and its forward-acceleration terms at many speeds [m/s] at once.

    Returns ``(A, B, A_eta, B_eta, A_kin)`` stacked over ``speeds``: ``A = M^-1 K`` and
    ``B = M^-1 F`` as :func:`roll_predictor.model.continuous_matrices` (one batched solve), and
    the changes per m/s² of forward acceleration ``a_x``: the model while accelerating is
    ``A + a_x (eta A_eta + A_kin)``, ``B + a_x eta B_eta``. ``A_kin`` is the kinematic term
    ``m V' beta`` of the lateral equation (``v_y = V beta`` with a varying V), absent from the
    constant-speed 3-DOF model. ``A_eta``, ``B_eta``: braking moves load to the front axle and
    a tyre's cornering stiffness grows with its load; with ``eta`` [m] the CG height times the
    stiffness' load sensitivity ``dln K / dln F_z``, the axle stiffnesses become
    ``K_f (1 - eta a_x / (g l_r))`` and ``K_r (1 + eta a_x / (g l_f))``. ``K`` and ``F`` are
    linear in the stiffnesses, so the difference at unit ``eta a_x`` is exact.
    """
    shifted = _load_shifted(vehicle)
    m = np.array([mass_matrix(vehicle, v) for v in speeds])
    k0 = np.array([stiffness_matrix(vehicle, v) for v in speeds])
    k1 = np.array([stiffness_matrix(shifted, v) for v in speeds])
    f0, f1 = input_vector(vehicle), input_vector(shifted)
    n = len(speeds)
    unit_beta = np.zeros((n, 4, 1))
    unit_beta[:, BETA, 0] = -vehicle.mass
    rhs = np.concatenate([k0, np.broadcast_to(f0[:, None], (n, 4, 1)), k1 - k0,
                          np.broadcast_to((f1 - f0)[:, None], (n, 4, 1)), unit_beta], axis=2)
    sol = np.linalg.solve(m, rhs)
    a_kin = np.zeros((n, 4, 4))
    a_kin[:, :, BETA] = sol[:, :, 10]
    return sol[:, :, :4], sol[:, :, 4], sol[:, :, 5:9], sol[:, :, 9], a_kin


def zoh_batch(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH ``(F, G)`` of stacked ``(A, B)`` over ``dt`` [s], one batched ``expm``.

    The same block-matrix exponential as :func:`roll_predictor.discrete.zoh`, for a stack:
    one call instead of one per speed bin (much faster with small matrices).
    """
    n, size = a.shape[0], a.shape[1]
    block = np.zeros((n, size + 1, size + 1))
    block[:, :size, :size] = a
    block[:, :size, size] = b
    e = expm(block * dt)
    return e[:, :size, :size], e[:, :size, size]


def _output_matrices(a: np.ndarray, b: np.ndarray, speed: float, config: IdentifyConfig
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Channel rows ``(C, D)`` linearised at the straight-ahead state (x = 0)."""
    rows = measurement.OutputRows.from_model(a, b, speed)
    # At (x = 0, delta = 1) the channel values are D and their Jacobian is C.
    d, c = measurement.channels(config.channels, config.mounting, np.zeros(4), 1.0, rows)
    return c, d


def _bin_models(vehicle: VehicleParams, config: IdentifyConfig, speeds: np.ndarray, dt: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Per-step model data from one model per speed bin.

    Returns ``(inverse, table)``: ``table[inverse[k]]`` holds, for step ``k``, the arrays
    ``F, G, C, D`` (ZOH and outputs at constant speed) and ``A_eta, B_eta, A_kin, C_eta, D_eta,
    C_kin`` (their changes per m/s² of forward acceleration, see
    :func:`continuous_batch`).
    """
    res = config.speed_resolution
    bins, inverse = np.unique((speeds / res).astype(int), return_inverse=True)
    centres = (bins + 0.5) * res  # bin centres, as DiscreteModelCache
    a, b, a_eta, b_eta, a_kin = continuous_batch(vehicle, centres)
    f, g = zoh_batch(a, b, dt)
    rows = []
    ay = config.channels.index("lateral_accel")
    for i, v in enumerate(centres):
        c, d = _output_matrices(a[i], b[i], v, config)
        c_eta, d_eta = _output_matrices(a[i] + a_eta[i], b[i] + b_eta[i], v, config)
        c_kin, _ = _output_matrices(a[i] + a_kin[i], b[i], v, config)
        c_kin[ay, BETA] += 1.0  # a_y = V (beta' + r) + V' beta
        rows.append((c, d, c_eta - c, d_eta - d, c_kin - c))
    c, d, c_eta, d_eta, c_kin = (np.asarray(col) for col in zip(*rows))
    table = (f, g, c, d, a_eta, b_eta, a_kin, c_eta, d_eta, c_kin)
    return inverse, table


def simulate_responses(vehicle: VehicleParams, seg: _FitSegment, config: IdentifyConfig,
                       eta: float = 0.0) -> np.ndarray:
    """Channel responses (N, n_ch, 6) of one segment, bias-free.

    Column 0 is the response to the measured steering from rest, column 1 to a unit constant
    steer, columns 2-5 the free responses to unit initial ``beta, r, phi_dot, phi``. ``eta``
    [m] scales the effect of forward acceleration on the axle stiffnesses
    (:func:`continuous_batch`); it enters to first order over each step.
    """
    inverse, table = _bin_models(vehicle, config, seg.speed_mid, seg.dt)
    f, g, c, d, a_eta, b_eta, a_kin, c_eta, d_eta, c_kin = (col[inverse] for col in table)
    ax = seg.accel_mid[:, None, None]
    f = f + seg.dt * ax * (eta * a_eta + a_kin)
    g = g + seg.dt * ax[:, :, 0] * eta * b_eta
    c = c + ax * (eta * c_eta + c_kin)
    d = d + ax[:, :, 0] * eta * d_eta
    n = len(seg.t)
    u = np.zeros((n, 4, _N_COLUMNS))
    u[:, :, 0] = g * seg.steer_mid[:, None]
    u[:, :, 1] = g
    states = np.empty((n, 4, _N_COLUMNS))
    x = np.zeros((4, _N_COLUMNS))
    x[:, 2:] = np.eye(4)
    for k in range(n):
        states[k] = x
        x = f[k] @ x + u[k]
    y = np.einsum("kci,kij->kcj", c, states)
    y[:, :, 0] += d * seg.steer[:, None]
    y[:, :, 1] += d
    return y


# ----------------------------------------------------------------------------- problem


class _Problem:
    """Residuals of the fitted vehicle parameters with the nuisance parameters projected out."""

    def __init__(self, base: VehicleParams, names: Sequence[str], segments: list[_FitSegment],
                 n_recordings: int, config: IdentifyConfig, std: np.ndarray) -> None:
        self.base, self.names, self.segments, self.config = base, list(names), segments, config
        self.n_ch = len(config.channels)
        self.n_rec = n_recordings
        self.weights = 1.0 / std
        self.n_linear = (1 + self.n_ch) * n_recordings + 4 * len(segments)

    def vehicle(self, theta: np.ndarray) -> VehicleParams:
        """Vehicle with the fitted parameters at ``base * exp(theta)`` (may raise ValueError).

        ``theta`` holds one log-multiplier per fitted parameter, then ``eta`` [m].
        """
        values = {n: getattr(self.base, n) * math.exp(v) for n, v in zip(self.names, theta)}
        return self.base.with_values(**values)

    def linear_parameter_names(self) -> list[str]:
        """Names of the nuisance parameters in solution order."""
        names = []
        for r in range(self.n_rec):
            names.append(f"steering_offset[{r}]")
            names += [f"{IMU_FIELD[c]}_bias[{r}]" for c in self.config.channels]
        for s in range(len(self.segments)):
            names += [f"{x}_0[{s}]" for x in ("beta", "r", "phi_dot", "phi")]
        return names

    def design(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted target ``z - y_steer`` (stacked) and nuisance design matrix."""
        vehicle = self.vehicle(theta)
        targets, blocks = [], []
        n_ch = self.n_ch
        for s, seg in enumerate(self.segments):
            y = simulate_responses(vehicle, seg, self.config, float(theta[-1]))
            n = len(seg.t)
            block = np.zeros((n, n_ch, self.n_linear))
            r0 = seg.segment.recording * (1 + n_ch)
            block[:, :, r0] = -y[:, :, 1]
            block[:, np.arange(n_ch), r0 + 1 + np.arange(n_ch)] = 1.0
            s0 = (1 + n_ch) * self.n_rec + 4 * s
            block[:, :, s0:s0 + 4] = y[:, :, 2:]
            w = self.weights
            targets.append(((seg.z - y[:, :, 0]) * w).ravel())
            blocks.append((block * w[None, :, None]).reshape(n * n_ch, -1))
        return np.concatenate(targets), np.vstack(blocks)

    def solve(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weighted residuals and nuisance solution at ``theta``."""
        target, phi = self.design(theta)
        # Normal equations on scaled columns (min-norm where the data cannot separate them).
        scale = np.sqrt(np.einsum("ij,ij->j", phi, phi))
        scale[scale == 0.0] = 1.0
        scaled = phi / scale
        p, *_ = np.linalg.lstsq(scaled.T @ scaled, scaled.T @ target, rcond=1e-10)
        p = p / scale
        return target - phi @ p, p

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """Projected weighted residuals (a large constant for an invalid vehicle)."""
        try:
            return self.solve(theta)[0]
        except ValueError:
            return np.full(self.size, _PENALTY)

    @property
    def size(self) -> int:
        """Number of residuals."""
        return sum(len(s.t) for s in self.segments) * self.n_ch

    def full_jacobian(self, theta: np.ndarray, p: np.ndarray, step: float = 1e-5) -> np.ndarray:
        """Jacobian of the weighted residuals w.r.t. ``[theta, nuisance]`` (nuisance held)."""
        target, phi = self.design(theta)
        base = target - phi @ p
        cols = []
        for i in range(len(theta)):
            shifted = theta.copy()
            shifted[i] += step
            t2, phi2 = self.design(shifted)
            cols.append((t2 - phi2 @ p - base) / step)
        return np.column_stack(cols + [-phi])

    def channel_rms(self, residuals: np.ndarray) -> np.ndarray:
        """Unweighted residual RMS per channel."""
        return np.sqrt(np.mean(residuals.reshape(-1, self.n_ch) ** 2, axis=0)) / self.weights


def autocorrelation_time(residuals: np.ndarray, max_lag: int) -> float:
    """Integrated autocorrelation time ``1 + 2 sum rho_k`` of a residual series (>= 1).

    The sum stops at the first non-positive autocorrelation or at ``max_lag`` samples.
    """
    x = residuals - np.mean(residuals)
    var = float(np.dot(x, x))
    if var <= 0.0:
        return 1.0
    tau = 1.0
    for k in range(1, min(max_lag, len(x) - 1) + 1):
        rho = float(np.dot(x[:-k], x[k:])) / var
        if rho <= 0.0:
            break
        tau += 2.0 * rho
    return tau


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class ParameterEstimate:
    """One fitted vehicle parameter.

    Attributes:
        name: vehicle field name; ``unit`` its unit.
        value: fitted value (nan when not identifiable).
        lower, upper: 95 % interval (nan when not computed).
        base: the value it starts from and keeps when not identifiable.
        identifiable: whether the data determine it.
        reason: why not (empty when identifiable).
        correlated_with, correlation: the most correlated other fitted parameter.
    """

    name: str
    unit: str
    value: float
    lower: float
    upper: float
    base: float
    identifiable: bool
    reason: str = ""
    correlated_with: str = ""
    correlation: float = math.nan

    @property
    def relative_half_width(self) -> float:
        """Half the interval width relative to the value [-]."""
        return 0.5 * (self.upper - self.lower) / abs(self.value)


@dataclass
class FitTrace:
    """Measured and fitted channels on the fit grid, segments joined by nan rows (for plots).

    ``channels`` names the columns of ``measured`` and ``fitted`` (yaw rate [rad/s], lateral
    specific force [m/s²], roll rate [rad/s]); ``t`` [s] is time within each recording.
    """

    channels: tuple[str, ...]
    t: np.ndarray
    measured: np.ndarray
    fitted: np.ndarray


@dataclass
class IdentificationResult:
    """What :func:`identify` found; :meth:`format_table` prints it."""

    vehicle: VehicleParams
    base: VehicleParams
    parameters: list[ParameterEstimate]
    fixed: dict[str, float]
    segments: list[Segment]
    standstill: list[StandstillEstimate]
    nuisance: dict[str, tuple[float, float]] = field(default_factory=dict)
    channel_rms: dict[str, float] = field(default_factory=dict)
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    autocorrelation_time: float = math.nan
    trace: FitTrace | None = None
    recordings: list[str] = field(default_factory=list)
    roll_gradient: "RollGradientFit | None" = None

    def estimate(self, name: str) -> ParameterEstimate:
        """Return the estimate of the fitted parameter ``name`` (``KeyError`` if not fitted)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def unidentifiable(self) -> list[str]:
        """Names of the fitted parameters the data cannot determine."""
        return [p.name for p in self.parameters if not p.identifiable]

    def format_table(self) -> str:
        """Human-readable report: parameter table, reasons, nuisance values, segments."""
        lines = [f"{'parameter':<27} {'value':>12} {'95 % interval':>27} {'base':>11}  "
                 "identifiable"]
        for p in self.parameters:
            if p.identifiable:
                interval = f"[{p.lower:.5g}, {p.upper:.5g}] +-{100 * p.relative_half_width:.1f}%"
                lines.append(f"{p.name:<27} {p.value:>12.5g} {interval:>27} {p.base:>11.5g}  "
                             f"yes")
            else:
                lines.append(f"{p.name:<27} {'-':>12} {'-':>27} {p.base:>11.5g}  no (kept base)")
        lines.append("units: " + ", ".join(f"{p.name} {p.unit}" for p in self.parameters))
        why = [f"  {p.name}: {p.reason}" for p in self.parameters if not p.identifiable]
        if why:
            lines += ["not identifiable from these data:"] + why
        strong = [f"  {p.name} ~ {p.correlated_with}: {p.correlation:+.3f}"
                  for p in self.parameters if abs(p.correlation) > 0.9]
        if strong:
            lines += ["strong parameter correlations:"] + strong
        if self.fixed:
            given = ", ".join(f"{k}={v:g}" for k, v in self.fixed.items())
            lines.append(f"given (--fix): {given}")
        lines += self._segment_lines() + self._nuisance_lines() + self._standstill_lines()
        if self.roll_gradient is not None:
            v = self.vehicle
            moment = v.sprung_mass * v.roll_moment_arm
            lines += self.roll_gradient.lines(moment / (v.roll_stiffness - moment * GRAVITY))
        return "\n".join(lines)

    def _segment_lines(self) -> list[str]:
        used = [s for s in self.segments if s.used]
        lines = [f"segments: {len(used)} of {len(self.segments)} used, "
                 f"{sum(s.duration for s in used):.1f} s"]
        for s in self.segments:
            lines.append(f"  [{s.recording}] {s.start:8.2f}-{s.stop:8.2f} s  excitation "
                         f"{s.excitation:.3f} m/s^2  {'used' if s.used else 'too little'}")
        if self.channel_rms:
            lines.append("residual RMS: " + ", ".join(f"{k} {v:.4g}"
                                                      for k, v in self.channel_rms.items())
                         + f"; autocorrelation time {self.autocorrelation_time:.1f} samples")
        if self.singular_values.size:
            lines.append("Jacobian singular values (fitted, log scale): " + ", ".join(
                f"{v:.3g}" for v in self.singular_values))
        return lines

    def _nuisance_lines(self) -> list[str]:
        if not self.nuisance:
            return []
        return ["nuisance (sensor offsets; +- 95 %):"] + [
            f"  {k:<22} {v:+.5g} +- {Z95 * s:.2g}" for k, v, s in
            ((k, *vs) for k, vs in self.nuisance.items() if not k.split("[")[0].endswith("_0"))]

    def _standstill_lines(self) -> list[str]:
        if not self.standstill:
            return ["standstill: no segment at rest for the IMU offsets"]
        lines = ["standstill (IMU offsets; offset and mount roll are one measurement, "
                 "road bank included):"]
        for s in self.standstill:
            lines.append(f"  [{s.recording}] {s.start:.2f}-{s.stop:.2f} s: acc_y offset "
                         f"{s.acc_y_offset:+.4f} m/s^2 or mount roll "
                         f"{math.degrees(s.mount_roll):+.3f} deg; gyro_x "
                         f"{s.gyro_x_offset:+.5f}, gyro_z {s.gyro_z_offset:+.5f} rad/s")
        return lines


# ----------------------------------------------------------------------------- fit


@dataclass
class _Fit:
    names: list[str]
    theta: np.ndarray
    covariance: np.ndarray
    nuisance: np.ndarray
    residuals: np.ndarray
    problem: _Problem
    at_bound: np.ndarray
    tau: float
    singular_values: np.ndarray


def _initial_eta(base: VehicleParams, config: IdentifyConfig) -> float:
    """Start of ``eta``: CG height times a typical truck-tyre load sensitivity of 0.8."""
    h_cg = base.sprung_mass * (base.roll_center_height + base.roll_moment_arm) / base.mass
    low, high = config.load_transfer_height
    return float(np.clip(0.8 * h_cg, low + 1e-3, high - 1e-3))


def _fit(base: VehicleParams, names: list[str], segments: list[_FitSegment], n_rec: int,
         config: IdentifyConfig, start: Mapping[str, float]) -> _Fit:
    """Two-pass weighted output-error fit of ``names`` and ``eta``, nuisance projected out.

    ``start`` maps names (and ``eta``) to starting log-multipliers (``eta`` in m).
    """
    low, high = math.log(config.bounds[0]), math.log(config.bounds[1])
    lower = np.r_[np.full(len(names), low), config.load_transfer_height[0]]
    upper = np.r_[np.full(len(names), high), config.load_transfer_height[1]]
    theta = np.array([start.get(n, 0.0) for n in names]
                     + [start.get("eta", _initial_eta(base, config))])
    std = np.array([_PRIOR_STD[c] for c in config.channels])
    for _ in range(2):
        problem = _Problem(base, names, segments, n_rec, config, std)
        sol = least_squares(problem.residuals, theta, bounds=(lower, upper), method="trf",
                            x_scale=1.0, diff_step=1e-4, ftol=1e-5, xtol=1e-4, max_nfev=40)
        theta = sol.x
        residuals, _ = problem.solve(theta)
        std = np.maximum(problem.channel_rms(residuals), 1e-6)
    problem = _Problem(base, names, segments, n_rec, config, std)
    residuals, p = problem.solve(theta)
    jac = problem.full_jacobian(theta, p)
    dof = max(len(residuals) - jac.shape[1], 1)
    scale = float(residuals @ residuals) / dof
    lag = max(1, int(config.autocorrelation_lag * config.rate))
    per_channel = residuals.reshape(-1, problem.n_ch)
    tau = max(autocorrelation_time(per_channel[:, i], lag) for i in range(problem.n_ch))
    cov = np.linalg.pinv(jac.T @ jac) * scale * tau
    n = len(names)
    at_bound = np.isclose(theta[:n], low, atol=1e-3) | np.isclose(theta[:n], high, atol=1e-3)
    sv = np.linalg.svd(jac[:, :n], compute_uv=False) if names else np.zeros(0)
    return _Fit(names, theta, cov, p, residuals, problem, at_bound, tau, sv)


def _verdicts(fit: _Fit, config: IdentifyConfig) -> list[ParameterEstimate]:
    n = len(fit.names)
    cov = fit.covariance[:n, :n]
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
    corr = cov / np.outer(sigma, sigma) if n else cov
    vehicle = fit.problem.vehicle(fit.theta)
    out = []
    for i, name in enumerate(fit.names):
        value = getattr(vehicle, name)
        half = Z95 * sigma[i]
        lower, upper = value * math.exp(-half), value * math.exp(half)
        rel = 0.5 * (upper - lower) / value
        if fit.at_bound[i]:
            reason = (f"the fit ran to its search bound ({value:.4g}, "
                      f"{config.bounds[0]:g}-{config.bounds[1]:g} x base)")
        elif not math.isfinite(rel) or rel > config.max_relative_ci:
            reason = (f"95 % interval +-{100 * rel:.0f} % is wider than "
                      f"+-{100 * config.max_relative_ci:.0f} %")
        else:
            reason = ""
        partner, rho = "", math.nan
        if n > 1:
            others = [j for j in range(n) if j != i]
            j = max(others, key=lambda k: abs(corr[i, k]))
            partner, rho = fit.names[j], float(corr[i, j])
        out.append(ParameterEstimate(name, FIELD_SPECS[name].unit, value, lower, upper,
                                     getattr(fit.problem.base, name), not reason, reason,
                                     partner, rho))
    return out


def _unexcited(base: VehicleParams, names: Sequence[str], segments: list[Segment],
               config: IdentifyConfig) -> list[ParameterEstimate]:
    best = max((s.excitation for s in segments), default=math.nan)
    if segments:
        reason = (f"too little excitation: no segment reaches std(V gyro_z) >= "
                  f"{config.min_excitation:g} m/s^2 (best {best:.3f} m/s^2)")
    else:
        reason = (f"no driving segment of >= {config.min_segment:g} s at >= "
                  f"{config.min_speed:g} m/s")
    return [ParameterEstimate(n, FIELD_SPECS[n].unit, math.nan, math.nan, math.nan,
                              getattr(base, n), False, reason) for n in names]


def _trace(fit: _Fit, segments: list[_FitSegment]) -> FitTrace:
    """Measured and fitted channels; residual = w (z - model), so model = z - residual / w."""
    problem = fit.problem
    res = fit.residuals.reshape(-1, problem.n_ch) / problem.weights
    gap = np.full((1, problem.n_ch), math.nan)
    ts, measured, fitted, row = [], [], [], 0
    for seg in segments:
        n = len(seg.t)
        ts += [seg.t, [math.nan]]
        measured += [seg.z, gap]
        fitted += [seg.z - res[row:row + n], gap]
        row += n
    return FitTrace(problem.config.channels, np.concatenate(ts), np.vstack(measured),
                    np.vstack(fitted))


def parse_assignments(items: Sequence[str]) -> dict[str, float]:
    """Parse ``NAME=VALUE`` strings (``--fix``) into ``{field: value}``; ``ValueError`` if bad."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or name not in FIELD_NAMES:
            raise ValueError(f"--fix {item!r}: expected NAME=VALUE with NAME one of "
                             f"{list(FIELD_NAMES)}")
        try:
            out[name] = float(value)
        except ValueError:
            raise ValueError(f"--fix {item!r}: {value!r} is not a number") from None
    return out


def identify(recordings: Sequence[Any], base: VehicleParams,
             config: IdentifyConfig = IdentifyConfig(),
             fixed: Mapping[str, float] | None = None,
             names: Sequence[str] | None = None) -> IdentificationResult:
    """Fit the vehicle parameters the recordings can identify; keep the rest at ``base``.

    Args:
        recordings: runs (see :func:`as_recording`), e.g. SimulationResults or CSV dictionaries.
        base: vehicle supplying the fixed parameters and the starting values.
        config: fit settings.
        fixed: ``{field: value}`` given by the user: applied to ``base`` and not fitted.
        names: display names of the recordings (default ``run0``, ``run1``...).
    """
    fixed = dict(fixed or {})
    base = from_overrides(base, fixed)
    recs = [as_recording(r, names[i] if names else f"run{i}") for i, r in enumerate(recordings)]
    if not recs:
        raise ValueError("identify needs at least one recording")
    free = [n for n in config.fit if n not in fixed]
    segments = [s for i, r in enumerate(recs) for s in find_segments(r, i, config)]
    standstill = [s for i, r in enumerate(recs) for s in standstill_offsets(r, i, config)]
    result = IdentificationResult(base, base, [], fixed, segments, standstill,
                                  recordings=[r.name for r in recs])
    used = [_resample(recs[s.recording], s, config) for s in segments if s.used]
    gradient = fit_roll_gradient(recs, standstill, config)
    if not used:
        result.parameters = _unexcited(base, free, segments, config)
        _apply_roll_gradient(result, gradient, config)
        return result
    dropped: list[ParameterEstimate] = []
    start: dict[str, float] = {}
    while True:
        fit = _fit(base, free, used, len(recs), config, start)
        start = dict(zip(free + ["eta"], fit.theta))
        estimates = _verdicts(fit, config)
        bad = [p for p in estimates if not p.identifiable]
        if not bad:
            break
        worst = max(bad, key=lambda p: p.relative_half_width if math.isfinite(
            p.relative_half_width) else math.inf)
        dropped.append(replace(worst, value=math.nan, lower=math.nan, upper=math.nan))
        free = [n for n in free if n != worst.name]
    _finish(result, fit, estimates, dropped, used)
    _apply_roll_gradient(result, gradient, config)
    return result


def _finish(result: IdentificationResult, fit: _Fit, estimates: list[ParameterEstimate],
            dropped: list[ParameterEstimate], used: list[_FitSegment]) -> None:
    order = {n: i for i, n in enumerate(FIELD_NAMES)}
    result.parameters = sorted(estimates + dropped, key=lambda p: order[p.name])
    result.vehicle = fit.problem.vehicle(fit.theta)
    n = len(fit.names)
    sigma = np.sqrt(np.maximum(np.diag(fit.covariance), 0.0))
    names = ["load_transfer_height"] + fit.problem.linear_parameter_names()
    values = np.r_[fit.theta[n:], fit.nuisance]
    result.nuisance = {name: (float(v), float(s)) for name, v, s in
                       zip(names, values, sigma[n:])}
    result.channel_rms = dict(zip(fit.problem.config.channels,
                                  map(float, fit.problem.channel_rms(fit.residuals))))
    result.singular_values = fit.singular_values
    result.autocorrelation_time = fit.tau
    result.trace = _trace(fit, used)

