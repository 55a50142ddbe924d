"""Sensor models of the truth plant: body-fixed IMU, road-wheel angle sensor, speed sensor.

IMU (REP-145): rigidly mounted on the sprung mass, axes aligned with the body (x forward, y left,
z up when level), at ``imu_height_above_roll_axis`` [m] above the roll axis and
``imu_longitudinal_offset`` [m] ahead of the CG. It measures

- angular velocity [rad/s] in body axes: ``gyro = (theta' + tau' + phi', r sin(chi), r cos(chi))``
  with ``chi = tau + phi`` the body roll relative to the road and ``r`` the yaw rate about the
  road normal;
- specific force [m/s²] in body axes, gravity included (``a - g``): level at rest
  ``acc = (0, 0, +9.81)``; at rest on a road banked by ``theta`` (> 0 left side up) with
  suspension roll ``phi``, ``acc_y = g sin(theta + phi)`` (> 0) and ``acc_z = g cos(theta + phi)``.

The acceleration of the IMU point is computed from the rigid-body kinematics in the rotating
road yaw frame (frame acceleration, relative, Coriolis, Euler and centripetal terms), not from a
linearisation; at small angles ``acc_y ~ a_y cos(phi) - h_imu phi'' + g sin(phi + theta)``.

Errors per channel: constant bias (configured value plus an optional random draw with
``*_bias_std``), a slowly drifting bias (random walk, ``*_bias_walk`` in unit/sqrt(s)) and white
noise (``*_noise``, standard deviation per sample). The steering sensor reads the front
road-wheel angle plus a constant offset, white noise and optional quantisation; the speed
sensor reads the forward speed plus white noise. Every channel has its own rate and timestamps
(``*_time_offset`` is the first sample's time). ``SensorConfig(noise=False)`` gives ideal
sensors (no noise, bias, offset, walk or quantisation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.vehicle import GRAVITY
from ..ranges import check_settings, setting

IMU_CHANNELS: tuple[str, ...] = ("gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z")


@dataclass(frozen=True)
class SensorConfig:
    """Sensor errors, rates and mounting; validated at construction (``ValueError``)."""

    PREFIX = "sensors"

    noise: bool = setting(
        "noisy sensors (false: ideal, no noise, bias, offset, walk or quantisation)", default=True)
    imu_rate_hz: float = setting("IMU sample rate", "Hz", 1.0, 2000.0, default=100.0)
    imu_height_above_roll_axis: float = setting(
        "IMU height above roll axis", "m", -3.0, 5.0, default=0.3)
    imu_longitudinal_offset: float = setting("IMU ahead of the CG", "m", -15.0, 15.0, default=0.0)
    gyro_noise: float = setting(
        "gyro white noise std per sample", "rad/s", 0.0, 1.0, default=0.002)
    acc_noise: float = setting(
        "accelerometer white noise std per sample", "m/s^2", 0.0, 10.0, default=0.05)
    gyro_x_bias: float = setting("constant gyro x bias", "rad/s", -1.0, 1.0, default=0.002)
    gyro_y_bias: float = setting("constant gyro y bias", "rad/s", -1.0, 1.0, default=0.0)
    gyro_z_bias: float = setting("constant gyro z bias", "rad/s", -1.0, 1.0, default=0.002)
    acc_x_bias: float = setting("constant accelerometer x bias", "m/s^2", -5.0, 5.0, default=0.0)
    acc_y_bias: float = setting("constant accelerometer y bias", "m/s^2", -5.0, 5.0, default=0.1)
    acc_z_bias: float = setting("constant accelerometer z bias", "m/s^2", -5.0, 5.0, default=0.0)
    gyro_bias_std: float = setting(
        "std of an extra random constant gyro bias drawn per run", "rad/s", 0.0, 1.0, default=0.0)
    acc_bias_std: float = setting(
        "std of an extra random constant accelerometer bias drawn per run", "m/s^2", 0.0, 5.0,
        default=0.0)
    gyro_bias_walk: float = setting(
        "gyro bias random walk", "rad/s/sqrt(s)", 0.0, 0.1, default=0.0001)
    acc_bias_walk: float = setting(
        "accelerometer bias random walk", "m/s^2/sqrt(s)", 0.0, 1.0, default=0.001)
    steering_rate_hz: float = setting("steering sensor rate", "Hz", 1.0, 1000.0, default=50.0)
    steering_noise: float = setting("steering white noise std", "rad", 0.0, 0.1, default=0.0005)
    steering_offset: float = setting("steering sensor offset", "rad", -0.2, 0.2, default=0.002)
    steering_quantum: float = setting(
        "steering quantisation step (0: off)", "rad", 0.0, 0.1, default=0.0)
    steering_time_offset: float = setting(
        "first steering sample time", "s", 0.0, 1.0, default=0.004)
    speed_rate_hz: float = setting("speed sensor rate", "Hz", 1.0, 1000.0, default=50.0)
    speed_noise: float = setting("speed white noise std", "m/s", 0.0, 5.0, default=0.05)
    speed_time_offset: float = setting("first speed sample time", "s", 0.0, 1.0, default=0.008)

    def __post_init__(self) -> None:
        """Validate the fields; ``ValueError`` names the field and its allowed range."""
        check_settings(self)

    def biases(self, rng: np.random.Generator) -> dict[str, float]:
        """Constant biases of one run: the configured values plus the optional random draw."""
        if not self.noise:
            return {name: 0.0 for name in IMU_CHANNELS}
        out = {}
        for name in IMU_CHANNELS:
            std = self.gyro_bias_std if name.startswith("gyro") else self.acc_bias_std
            extra = float(rng.normal(0.0, std)) if std else 0.0
            out[name] = getattr(self, f"{name}_bias") + extra
        return out


def imu_ideal(aux: dict[str, np.ndarray], track_width: float, roll_center_height: float,
              height: float, offset: float) -> dict[str, np.ndarray]:
    """Error-free gyro [rad/s] and specific force [m/s²] in body axes from plant records.

    ``aux`` holds arrays named as :data:`roll_predictor.plant.dynamics.AUX_FIELDS`; ``height``
    is the IMU height above the roll axis [m], ``offset`` its distance ahead of the CG [m].
    """
    vy, r, rd = aux["vy"], aux["yaw_rate"], aux["yaw_accel"]
    phi, phid, phidd = aux["roll"], aux["roll_rate"], aux["roll_accel"]
    tau, taud, taudd = aux["tip_angle"], aux["tip_rate"], aux["tip_accel"]
    theta, thetad = aux["bank"], aux["bank_rate"]
    c = 0.5 * track_width * np.where(aux["pivot"] == 0, 1.0, aux["pivot"])
    ct, stau = np.cos(tau), np.sin(tau)
    chi = tau + phi
    cchi, schi = np.cos(chi), np.sin(chi)
    chid = taud + phid
    chidd = taudd + phidd
    ry, rz = c * ct - roll_center_height * stau, c * stau + roll_center_height * ct
    oy, oz = -height * schi, height * cchi
    # IMU point relative to G (the ground point below the CG, at (c, 0) from the pivot O).
    rho_y = ry + oy - c
    rho_yd = -rz * taud - oz * chid
    rho_ydd = -rz * taudd - oz * chidd - ry * taud ** 2 - oy * chid ** 2
    rho_zdd = ry * taudd + oy * chidd - rz * taud ** 2 - oz * chid ** 2
    a_x = aux["speed_dot"] - r * vy - 2.0 * r * rho_yd - rd * rho_y - r ** 2 * offset
    a_y = aux["ay"] + rho_ydd + rd * offset - r ** 2 * rho_y
    a_z = rho_zdd
    f_y = a_y + GRAVITY * np.sin(theta)
    f_z = a_z + GRAVITY * np.cos(theta)
    return {
        "gyro_x": thetad + chid,
        "gyro_y": r * schi,
        "gyro_z": r * cchi,
        "acc_x": a_x,
        "acc_y": cchi * f_y + schi * f_z,
        "acc_z": -schi * f_y + cchi * f_z,
    }


def random_walk(rng: np.random.Generator, n: int, step_std: float) -> np.ndarray:
    """Random walk of ``n`` samples starting at 0 with per-step standard deviation."""
    if step_std <= 0.0 or n == 0:
        return np.zeros(n)
    steps = rng.normal(0.0, step_std, n)
    steps[0] = 0.0
    return np.cumsum(steps)


def corrupt_imu(ideal: dict[str, np.ndarray], config: SensorConfig, rng: np.random.Generator
                ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Add bias, drift and noise; returns (measured channels, total bias per channel)."""
    n = len(ideal["gyro_x"])
    constant = config.biases(rng)
    dt = 1.0 / config.imu_rate_hz
    measured, bias = {}, {}
    for name in IMU_CHANNELS:
        gyro = name.startswith("gyro")
        if config.noise:
            walk = config.gyro_bias_walk if gyro else config.acc_bias_walk
            b = constant[name] + random_walk(rng, n, walk * math.sqrt(dt))
            white = rng.normal(0.0, config.gyro_noise if gyro else config.acc_noise, n)
        else:
            b = np.zeros(n)
            white = 0.0
        bias[name] = b
        measured[name] = ideal[name] + b + white
    return measured, bias


def corrupt_steering(angle: np.ndarray, config: SensorConfig, rng: np.random.Generator
                     ) -> np.ndarray:
    """Measured road-wheel angle [rad]: offset, white noise and optional quantisation."""
    if not config.noise:
        return angle.copy()
    out = angle + config.steering_offset + rng.normal(0.0, config.steering_noise, len(angle))
    if config.steering_quantum > 0.0:
        out = np.round(out / config.steering_quantum) * config.steering_quantum
    return out


def corrupt_speed(speed: np.ndarray, config: SensorConfig, rng: np.random.Generator
                  ) -> np.ndarray:
    """Measured forward speed [m/s] with white noise."""
    if not config.noise:
        return speed.copy()
    return speed + rng.normal(0.0, config.speed_noise, len(speed))
