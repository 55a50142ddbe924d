"""Reading recordings, finding driving and standstill segments, resampling onto the fit grid.

A :class:`Recording` comes from a plant CSV directory, a rosbag2 (read like the node reads it)
or a simulation; :func:`find_segments` and :func:`standstill_offsets` cut it into the spans the
fits use, and :func:`resample` puts a driving segment on the uniform fit grid. Times in seconds,
angles in radians, SI units throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .config import IMU_FIELD, IdentifyConfig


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
        from ..plant import read_csv

        return as_recording(read_csv(path), str(path))
    from ..bag.fast import samples
    from ..bag.plan import load_parameters, make_plan
    from ..inputs import rotation_matrix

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


def time_runs(t: np.ndarray, mask: np.ndarray, max_gap: float, min_duration: float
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


def speed_at(rec: Recording, t: np.ndarray) -> np.ndarray:
    return np.interp(t, rec.speed["t"], rec.speed["speed"])


def find_segments(rec: Recording, index: int, config: IdentifyConfig) -> list[Segment]:
    """Driving segments of sufficient speed, with their excitation and whether they are used."""
    t = rec.imu["t"]
    covered = ((t >= max(rec.steering["t"][0], rec.speed["t"][0]))
               & (t <= min(rec.steering["t"][-1], rec.speed["t"][-1])))
    speed = speed_at(rec, t)
    out = []
    for i0, i1 in time_runs(t, covered & (speed >= config.min_speed), config.max_gap,
                            config.min_segment):
        excitation = float(np.std(speed[i0:i1] * rec.imu["gyro_z"][i0:i1]))
        out.append(Segment(index, float(t[i0]), float(t[i1 - 1]), excitation,
                           excitation >= config.min_excitation))
    return out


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
    still = inside & (np.abs(speed_at(rec, t)) <= config.standstill_speed)
    out = []
    for i0, i1 in time_runs(t, still, config.max_gap, config.min_standstill):
        mean = {k: float(np.mean(rec.imu[k][i0:i1])) for k in ("acc_y", "acc_z", "gyro_x",
                                                                "gyro_z")}
        out.append(StandstillEstimate(
            index, float(t[i0]), float(t[i1 - 1]), acc_y_offset=mean["acc_y"],
            mount_roll=math.atan2(mean["acc_y"], mean["acc_z"]),
            gyro_x_offset=mean["gyro_x"], gyro_z_offset=mean["gyro_z"], samples=i1 - i0))
    return out


@dataclass(frozen=True)
class FitSegment:
    """A segment resampled on the uniform fit grid (step ``dt``)."""

    segment: Segment
    t: np.ndarray          # (N,) grid times [s]
    z: np.ndarray          # (N, n_ch) measured channels
    steer: np.ndarray      # (N,) road-wheel angle at the grid times [rad]
    steer_mid: np.ndarray  # (N,) road-wheel angle held over each step [rad]
    speed_mid: np.ndarray  # (N,) speed over each step [m/s]
    accel_mid: np.ndarray  # (N,) forward acceleration dV/dt over each step [m/s²]
    dt: float


def resample(rec: Recording, seg: Segment, config: IdentifyConfig) -> FitSegment:
    dt = 1.0 / config.rate
    t = seg.start + dt * np.arange(int((seg.stop - seg.start) / dt) + 1)
    mid = t + 0.5 * dt
    z = np.column_stack([np.interp(t, rec.imu["t"], rec.imu[IMU_FIELD[c]])
                         for c in config.channels])
    steer = rec.steering
    return FitSegment(seg, t, z, np.interp(t, steer["t"], steer["angle"]),
                       np.interp(mid, steer["t"], steer["angle"]), speed_at(rec, mid),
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
