"""A cab on its own roll suspension, and the IMU mounted on it (a plant option).

A tractor's cab sits on the frame on its own springs and dampers (air-suspended cabs roll
0.5-1.5 deg per m/s² of lateral acceleration relative to the frame, with a roll mode of about
1.5-3 Hz). An IMU bolted to the cab then sees the cab's roll, not the frame's: its roll gyro
reads ``phi' + psi'`` and the gravity term of its lateral specific force is
``g sin(phi + psi + theta)``, with ``psi`` the cab's roll relative to the frame (> 0 right side
down, like ``phi``).

The cab is light next to the truck, so its reaction on the frame is neglected (one-way
coupling) and its relative roll is integrated from the frame's recorded motion:

    psi'' = omega² (G f_y - psi) - 2 zeta omega psi' - phi''_frame

``omega = 2 pi frequency`` [rad/s] the cab roll mode, ``zeta`` its damping ratio, ``G``
[rad/(m/s²)] the cab roll gradient and ``f_y`` [m/s²] the lateral specific force at the cab
mount in frame axes (gravity included: what tilts the cab is the lateral load in the frame's
axes). The ``-phi''`` term is the cab's inertia about its mount: a sudden frame roll leaves the
cab behind. In a steady turn ``psi = G f_y = G (a_y + g sin(phi))``, i.e. ``G`` per m/s² of
the frame's lateral specific force.

The IMU is ``imu_height_above_mount`` [m] above the cab mount, which is
``mount_height_above_roll_axis`` [m] above the frame's roll axis. Its specific force is that of
the frame point at the same height, rotated by ``psi`` into cab axes, minus the tangential
acceleration of the cab's own roll, ``h psi''``; its gyro adds ``psi'`` about x and rotates the
yaw rate by ``psi``. Units SI, angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from ..ranges import check_settings, setting


def _cab(unit: str, low: float, high: float, description: str, default: Any) -> Any:
    return setting(description, unit, low, high, default=default, ros=False)


@dataclass(frozen=True)
class CabConfig:
    """Cab roll suspension and IMU position on the cab; validated at construction."""

    PREFIX = "cab"

    roll_gradient: float = _cab("rad/(m/s^2)", 0.0, 0.1,
                                "cab roll relative to the frame per m/s² of lateral specific "
                                "force", math.radians(1.0))
    frequency: float = _cab("Hz", 0.3, 20.0, "cab roll mode (undamped natural frequency)", 2.0)
    damping_ratio: float = _cab("-", 0.01, 2.0, "cab roll mode damping ratio", 0.3)
    mount_height_above_roll_axis: float = _cab("m", -2.0, 5.0,
                                               "cab mount (its roll axis) above the frame's "
                                               "roll axis", 0.6)
    imu_height_above_mount: float = _cab("m", -1.0, 3.0, "IMU above the cab mount", 0.5)

    def __post_init__(self) -> None:
        """Validate every field (``ValueError`` naming the field and range)."""
        check_settings(self)

    @property
    def imu_height_above_roll_axis(self) -> float:
        """Height [m] of the IMU above the frame's roll axis."""
        return self.mount_height_above_roll_axis + self.imu_height_above_mount


def cab_roll(t: np.ndarray, lateral_force: np.ndarray, frame_roll_accel: np.ndarray,
             cab: CabConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cab roll relative to the frame: angle [rad], rate [rad/s], acceleration [rad/s²].

    ``lateral_force`` is the frame-axes lateral specific force at the mount [m/s²] and
    ``frame_roll_accel`` the frame's roll acceleration [rad/s²], both at the times ``t`` [s]
    (uniform steps); the cab starts at rest in equilibrium with the first sample. Exact
    zero-order-hold integration of the linear mode between samples.
    """
    w = 2.0 * math.pi * cab.frequency
    a = np.array([[0.0, 1.0], [-w * w, -2.0 * cab.damping_ratio * w]])
    u = w * w * cab.roll_gradient * np.asarray(lateral_force, dtype=float) \
        - np.asarray(frame_roll_accel, dtype=float)
    n = len(t)
    out = np.zeros((n, 2))
    if n == 0:
        return out[:, 0], out[:, 1], out[:, 0]
    out[0] = (cab.roll_gradient * float(lateral_force[0]), 0.0)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    block = np.zeros((3, 3))
    block[:2, :2] = a
    block[1, 2] = 1.0
    e = expm(block * dt)
    f, g = e[:2, :2], e[:2, 2]
    for k in range(1, n):
        out[k] = f @ out[k - 1] + g * u[k - 1]
    psi, psid = out[:, 0], out[:, 1]
    return psi, psid, a[1, 0] * psi + a[1, 1] * psid + u


def cab_imu(frame_at_mount: dict[str, np.ndarray], frame_at_imu: dict[str, np.ndarray],
            t: np.ndarray, frame_roll_accel: np.ndarray, cab: CabConfig
            ) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Error-free IMU channels of an IMU on the cab, and the cab's relative roll [rad].

    ``frame_at_mount`` and ``frame_at_imu`` are :func:`.sensors.imu_ideal` outputs for points
    rigid with the frame at the mount's and at the IMU's height.
    """
    psi, psid, psidd = cab_roll(t, frame_at_mount["acc_y"], frame_roll_accel, cab)
    c, s = np.cos(psi), np.sin(psi)
    fy, fz = frame_at_imu["acc_y"], frame_at_imu["acc_z"]
    gy, gz = frame_at_imu["gyro_y"], frame_at_imu["gyro_z"]
    out = dict(frame_at_imu)
    out["gyro_x"] = frame_at_imu["gyro_x"] + psid
    out["gyro_y"] = c * gy + s * gz
    out["gyro_z"] = -s * gy + c * gz
    out["acc_y"] = c * fy + s * fz - cab.imu_height_above_mount * psidd
    out["acc_z"] = -s * fy + c * fz
    return out, psi
