"""Physical plausibility ranges of the inputs (parameters ``plausibility.*``, no rclpy).

A sample outside its range cannot come from a driving truck: it is a sensor, bus or software
fault, and the pipeline drops it and counts it like a non-finite value, before it can reach
the filter. The defaults are wide for a heavy truck (a margin of two to ten over what one can
do) so that clean driving never loses a sample:

=====================  ==========  ============================================================
road-wheel angle       1.0 rad     a truck's steering lock is 40-55 deg (0.7-0.95 rad)
road-wheel rate        3.0 rad/s   a fast hand-wheel input (2 turns/s) at ratio 20: 0.6 rad/s
yaw rate               2.0 rad/s   a tight turn at walking pace ~0.5 rad/s, a lane change ~0.4
roll rate              2.0 rad/s   a rollover itself starts at well under 1 rad/s
lateral specific force 30 m/s²     tyres give at most ~1 g; the rest is vibration headroom
speed                  50 m/s      180 km/h
=====================  ==========  ============================================================

The IMU limits apply to the channels the filter uses, in the vehicle frame (after the mounting
rotation), so a huge value on an axis the rotation does not mix in is harmless. The steering
rate is checked against the last accepted sample: a change of the road-wheel angle by more than
``max_steering_rate * dt + STEERING_RATE_SLACK`` within ``dt`` is a glitch. Since the check is
against the last *accepted* sample, the allowed change grows while samples are dropped, so a
real fast steering input is followed again within ``max_steering_angle / max_steering_rate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..ranges import check_settings, setting

#: Change of the road-wheel angle [rad] always allowed between two samples (sensor noise and
#: quantisation, which make the sample-to-sample rate of a fast steering sensor large).
STEERING_RATE_SLACK = 0.02

#: IMU channel -> the limit that applies to it.
CHANNEL_LIMITS: dict[str, str] = {"yaw_rate": "max_yaw_rate", "roll_rate": "max_roll_rate",
                                  "lateral_accel": "max_specific_force"}


@dataclass(frozen=True)
class PlausibilityConfig:
    """Largest magnitude each input can physically have (parameters ``plausibility.*``)."""

    PREFIX = "plausibility"

    max_steering_angle: float = setting(
        "largest road-wheel angle magnitude (after steering.ratio)", "rad", 0.05, 10.0,
        default=1.0)
    max_steering_rate: float = setting(
        "largest road-wheel angle rate between two samples", "rad/s", 0.05, 1000.0, default=3.0)
    max_yaw_rate: float = setting(
        "largest yaw rate (IMU z, vehicle frame)", "rad/s", 0.05, 100.0, default=2.0)
    max_roll_rate: float = setting(
        "largest roll rate (IMU x, vehicle frame)", "rad/s", 0.05, 100.0, default=2.0)
    max_specific_force: float = setting(
        "largest lateral specific force (IMU y, vehicle frame)", "m/s^2", 1.0, 1000.0,
        default=30.0)
    max_speed: float = setting(
        "largest forward speed magnitude", "m/s", 1.0, 1000.0, default=50.0)

    def __post_init__(self) -> None:
        """Validate ranges; ``ValueError`` names the parameter."""
        check_settings(self)

    def steering(self, delta: float, previous: float, dt: float) -> str:
        """Why road-wheel angle ``delta`` [rad] is implausible ('' if it is plausible).

        ``previous`` is the last accepted angle [rad], ``dt`` [s] the time since (NaN: none).
        """
        if abs(delta) > self.max_steering_angle:
            return f"road-wheel angle {delta:.3g} rad outside ±{self.max_steering_angle:g} rad"
        if math.isfinite(dt) and abs(delta - previous) > (self.max_steering_rate * dt
                                                          + STEERING_RATE_SLACK):
            return (f"road-wheel angle step {delta - previous:.3g} rad in {dt:.3g} s faster "
                    f"than {self.max_steering_rate:g} rad/s")
        return ""

    def speed(self, speed: float) -> str:
        """Why ``speed`` [m/s] is implausible ('' if it is plausible)."""
        if abs(speed) > self.max_speed:
            return f"speed {speed:.3g} m/s outside ±{self.max_speed:g} m/s"
        return ""

    def channel(self, name: str, value: float) -> str:
        """Why IMU channel ``name`` (vehicle frame) of ``value`` is implausible ('' if not)."""
        limit = getattr(self, CHANNEL_LIMITS[name])
        if abs(value) > limit:
            return f"{name} {value:.3g} outside ±{limit:g}"
        return ""
