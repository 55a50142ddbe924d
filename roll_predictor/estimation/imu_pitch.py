"""The IMU's pitch above the horizontal, and the yaw rate it mixes into the roll gyro.

On a road with grade ``gamma`` (nose-up > 0), or with the IMU tilted nose-up by ``epsilon`` in
its mount, the yaw rate has a component along the sensor's x axis: the roll gyro reads
``chi' + r tan(gamma + epsilon)`` (ZYX Euler kinematics; ``chi`` the roll relative to the
gravity-aligned frame, ``r`` the yaw rate). In a 12 m turn at 5 m/s (``r`` = 0.4 rad/s) a 2 deg
grade is 0.8 deg/s of false roll rate: integrated through a turn, degrees of roll or bank.

The longitudinal specific force tells the pitch: ``f_x = dV/dt - r v_y + g sin(pitch)``. With
``V`` the measured speed and ``v_y = V tan(beta)`` from the estimate, :class:`ImuPitch` takes
``g sin(pitch) = f_x - dV/dt + r v_y`` through two first-order low-passes of time constant
``tau`` (the speed's derivative taken as that of its low-passed value, ``(V - V_lp) / tau``,
so that ``f_x`` and ``dV/dt`` see the same filter and speed noise is not differentiated), and
:func:`corrected_roll_rate` removes ``gyro_z tan(pitch)`` from the roll gyro. Grade changes
over tens of metres and the mount tilt not at all; ``tau`` = 0.5 s follows both at yard speeds.
The speed must describe the same moment as the IMU sample (``speed.delay``,
:mod:`roll_predictor.input_delay`). SI units, radians.
"""

from __future__ import annotations

import math

from ..model.vehicle import GRAVITY

#: Time constant [s] of each of the two low-passes.
PITCH_TIME_CONSTANT = 0.5
#: Uncertainty [m/s²] of ``r v_y`` (0.18 deg of pitch) at which the pitch follows at half speed.
FORCE_STD = 0.03


class ImuPitch:
    """Low-passed pitch [rad] of the IMU's x axis above the horizontal (grade plus mount tilt)."""

    def __init__(self, tau: float = PITCH_TIME_CONSTANT) -> None:
        self.tau = tau
        self.pitch = 0.0
        self._speed = math.nan  # low-passed speed [m/s]
        self._force = 0.0  # low-passed f_x + r v_y [m/s²]
        self._doubt = 0.0  # low-passed uncertainty |r| std(v_y) of it [m/s²]
        self._sine = 0.0  # second low-pass of g sin(pitch) [m/s²]

    def reset(self) -> None:
        """Start again from a level IMU (after a reset of the filter)."""
        self.__init__(self.tau)

    def update(self, dt: float, accel_x: float, speed: float, yaw_rate: float,
               lateral_velocity: tuple[float, float]) -> float:
        """Take one IMU step and return the pitch [rad].

        ``dt`` [s], ``accel_x`` [m/s²], ``speed`` [m/s], ``yaw_rate`` [rad/s] and
        ``lateral_velocity`` ``(v_y, std)`` [m/s] of the estimate. The pitch follows only as
        far as ``r v_y`` is known: the second low-pass's gain is scaled by
        ``1 / (1 + (u / FORCE_STD)²)`` with ``u`` the uncertainty ``|r| std`` through the first
        low-pass (what of it the first low-pass still holds), so a fast turn on an uncertain
        side slip holds the pitch where it was instead of taking the side slip's error for
        grade, also for a while after it. A step that is not finite and positive (the first
        one) starts the low-passes at the sample, steady.
        """
        v_y, v_y_std = lateral_velocity
        force = accel_x + yaw_rate * v_y
        doubt = abs(yaw_rate) * v_y_std
        if not (math.isfinite(self._speed) and dt > 0.0):
            self._speed, self._force, self._doubt = speed, force, doubt
            self._sine = force
        else:
            a = -math.expm1(-dt / self.tau)
            self._speed += a * (speed - self._speed)
            self._force += a * (force - self._force)
            self._doubt += a * (doubt - self._doubt)
            trust = 1.0 / (1.0 + (self._doubt / FORCE_STD) ** 2)
            self._sine += a * trust * (self._force - (speed - self._speed) / self.tau
                                       - self._sine)
        self.pitch = math.asin(max(-1.0, min(1.0, self._sine / GRAVITY)))
        return self.pitch


def corrected_roll_rate(roll_rate: float, yaw_rate: float, pitch: float) -> float:
    """Roll gyro [rad/s] without the yaw rate a pitch of ``pitch`` [rad] mixes into it."""
    return roll_rate - yaw_rate * math.tan(pitch)
