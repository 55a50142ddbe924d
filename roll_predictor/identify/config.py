"""Settings of :func:`roll_predictor.identify.identify` and the channel names it fits."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..estimation.measurement import ImuMounting
from ..model.vehicle import DEFAULT_FIT, FITTABLE

#: IMU field measuring each model channel.
IMU_FIELD = {"yaw_rate": "gyro_z", "roll_rate": "gyro_x", "lateral_accel": "acc_y"}
#: Two-sided 95 % quantile of the normal distribution.
Z95 = 1.959963984540054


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
        turn_max_relative_ci: the roll gradient is unidentifiable when its 95 % half-width
            exceeds this fraction (stricter than ``max_relative_ci``: the gradient alone sets
            the roll stiffness, and roll and load transfer are proportional to it).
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
    turn_max_relative_ci: float = 0.25

    def __post_init__(self) -> None:
        """Validate; ``ValueError`` names the setting."""
        unknown = [n for n in self.fit if n not in FITTABLE]
        if unknown:
            raise ValueError(f"identify.fit: cannot fit {unknown}; choose among "
                             f"{list(FITTABLE)}")
        for name in ("rate", "min_speed", "min_segment", "max_gap", "max_relative_ci",
                     "speed_resolution", "min_standstill", "autocorrelation_lag",
                     "accel_smoothing", "turn_min_speed", "turn_smoothing", "turn_max_jerk",
                     "turn_min_excitation", "turn_min_duration", "turn_max_relative_ci"):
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
