"""What an IMU's yaw-rate, roll-rate and lateral specific-force channels mean in state terms.

State ``x = [beta, r, phi_dot, phi, ...]`` and steer ``delta`` as in :mod:`roll_predictor.model`;
optionally the road bank ``theta`` (> 0 left side up, the road rolled the same way as a
positive ``phi``) and its rate at ``x[bank]``, ``x[bank + 1]``. Three mountings
(``imu.mounting``):

``body``
    Rigid on the sprung mass (cab or frame above the suspension), ``lever_arm`` [m] above the
    roll axis, raw specific force (REP-145: gravity included)::

        gyro_z = r cos(phi),  gyro_x = phi_dot + theta_dot,
        acc_y  = a_y cos(phi) + g sin(phi + theta) - h phi_ddot   (+ bias)

    The ``g sin(phi + theta)`` term is what makes roll observable from the accelerometer; the
    body's roll rate relative to the ground is ``phi_dot + theta_dot``. On a cab with its own
    roll suspension ``phi`` is the cab's roll (frame plus cab, ``cab_roll_gradient``:
    :meth:`ImuMounting.roll_model`).
``chassis``
    On the unsprung axle or a chassis part that does not roll: ``gyro_z = r``,
    ``acc_y = a_y + g sin(theta)`` (+ bias); there is no roll-rate channel.
``gravity_compensated``
    On the sprung mass, but the IMU driver already removed gravity:
    ``acc_y = a_y cos(phi) - h phi_ddot``; gyros as ``body``.

``a_y`` is the kinematic lateral acceleration ``V (beta' + r)``; on a banked road it is the tyre
forces' share minus gravity's ``g sin(theta)``, which the model rows carry when the bank is a
state. Functions return the predicted channel (bias excluded) and its Jacobian with respect to
``x``, so the estimator can do an extended (linearised-at-the-prediction) update; the
arithmetic is the compiled :mod:`roll_predictor.kernels.imu`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Sequence

import numpy as np

from ..kernels import imu
from ..model.vehicle import GRAVITY, VehicleParams
from ..model.yaw_roll import PHI_DOT
from ..model.yaw_roll import ay_row as model_ay_row
from ..ranges import check_settings, setting

CHANNELS: tuple[str, ...] = ("yaw_rate", "roll_rate", "lateral_accel")
_CODES = dict(zip(CHANNELS, (imu.YAW_RATE, imu.ROLL_RATE, imu.LATERAL_ACCEL)))
#: Least share of a body's roll gradient :meth:`ImuMounting.frame_model` leaves the frame (a
#: learned body roll below the configured cab's alone: the cab is softer in the configuration
#: than on the truck).
MIN_FRAME_SHARE = 0.1


class Mounting(str, Enum):
    """Where and how the IMU is mounted (the ``imu.mounting`` parameter)."""

    BODY = "body"
    CHASSIS = "chassis"
    GRAVITY_COMPENSATED = "gravity_compensated"


_KINDS = {Mounting.BODY: imu.BODY, Mounting.CHASSIS: imu.CHASSIS,
          Mounting.GRAVITY_COMPENSATED: imu.GRAVITY_COMPENSATED}


@dataclass(frozen=True)
class ImuMounting:
    """IMU mounting model (parameters ``imu.mounting``, ``imu.lever_arm``)."""

    PREFIX = "imu"

    kind: Mounting = setting(
        "IMU mounting model: body (on the sprung mass, raw specific force), chassis (does not "
        "roll), gravity_compensated", choices=tuple(m.value for m in Mounting),
        name="imu.mounting", read_only=True, default=Mounting.BODY)
    lever_arm: float = setting(
        "height of the IMU above the roll axis (sprung mountings)", "m", -3.0, 3.0, default=0.3)
    cab_roll_gradient: float = setting(
        "roll of the IMU's body relative to the frame per m/s^2 of lateral specific force: 0 "
        "for an IMU on the frame or a rigid cab; an air-suspended cab rolls 0.5-1.5 deg/(m/s^2) "
        "(0.009-0.026 rad/(m/s^2)); body mounting only", "rad/(m/s^2)", 0.0, 0.05,
        read_only=True, default=0.0)

    def __post_init__(self) -> None:
        """Validate; ``ValueError`` names the field and range."""
        check_settings(self)
        object.__setattr__(self, "kind", Mounting(self.kind))

    @property
    def code(self) -> int:
        """The mounting's code in :mod:`roll_predictor.kernels.imu`."""
        return _KINDS[self.kind]

    @property
    def has_roll_rate(self) -> bool:
        """Whether a roll-rate channel exists (the IMU rolls with the body)."""
        return self.kind is not Mounting.CHASSIS

    def roll_model(self, vehicle: VehicleParams) -> VehicleParams:
        """Return the vehicle whose roll is that of the IMU's body: frame plus cab (quasi-static).

        A cab on its own suspension rolls ``psi = G_c f_y`` relative to the frame, ``f_y =
        a_y + g phi_f`` the frame's lateral specific force, and the frame ``phi_f = G_f a_y``
        with ``G_f = m_s h_s / (K_phi - m_s g h_s)``: the IMU's body rolls
        ``G_b = G_f + G_c (1 + g G_f)`` per m/s² of lateral acceleration. The roll stiffness
        is lowered to ``K_b = m_s h_s (1 / G_b + g)`` (that gradient) and the damping scaled
        by ``sqrt(K_b' / K')`` (``K' = K_phi - m_s g h_s``: the roll mode's damping ratio
        kept). ``vehicle`` itself when ``cab_roll_gradient`` is 0 or the IMU is not on the
        body with raw specific force.
        """
        return self._with_cab(vehicle, 1.0)

    def frame_model(self, body: VehicleParams) -> VehicleParams:
        """Return the frame's vehicle of a body's roll model (the inverse of :meth:`roll_model`).

        The frame keeps at least :data:`MIN_FRAME_SHARE` of the body's roll gradient.
        """
        return self._with_cab(body, -1.0)

    def frame_gradient(self, body: float) -> float:
        """Return the frame's roll gradient [rad/(m/s²)] under the body gradient ``body``.

        ``G_f = (G_b - G_c) / (1 + g G_c)``, at least :data:`MIN_FRAME_SHARE` of ``body``;
        ``body`` itself without a cab on a body mounting.
        """
        cab = self.cab_roll_gradient
        if cab == 0.0 or self.kind is not Mounting.BODY:
            return body
        return max((body - cab) / (1.0 + GRAVITY * cab), MIN_FRAME_SHARE * body)

    def _with_cab(self, vehicle: VehicleParams, sign: float) -> VehicleParams:
        """``vehicle`` with the cab's roll gradient added (``sign`` 1) or removed (-1)."""
        cab = self.cab_roll_gradient
        if cab == 0.0 or self.kind is not Mounting.BODY:
            return vehicle
        moment = vehicle.sprung_mass * vehicle.roll_moment_arm
        stiffness = vehicle.roll_stiffness - moment * GRAVITY
        gradient = moment / stiffness
        if sign > 0.0:
            gradient = gradient + cab * (1.0 + GRAVITY * gradient)
        else:
            gradient = self.frame_gradient(gradient)
        new = moment / gradient
        return vehicle.with_values(
            roll_stiffness=new + moment * GRAVITY,
            roll_damping=vehicle.roll_damping * math.sqrt(new / stiffness))


@dataclass(frozen=True)
class OutputRows:
    """Linear output rows of the model at one speed, shared by all channels.

    ``a_y = ay . x + ay_feed delta`` [m/s²] and ``phi_ddot = roll_acc . x + roll_acc_feed delta``
    [rad/s²], from the continuous A (n x n) and B (n,) at ``speed`` [m/s]; the state starts
    with ``[beta, r, phi_dot, phi]`` and may carry further states (e.g. force disturbances).
    ``stacked`` (2 x n) and ``feeds`` (2,) are the same rows packed for the kernel.
    """

    ay: np.ndarray
    ay_feed: float
    roll_acc: np.ndarray
    roll_acc_feed: float
    stacked: np.ndarray = field(init=False, repr=False, compare=False)
    feeds: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Pack the rows for :func:`roll_predictor.kernels.imu.channels`."""
        object.__setattr__(self, "stacked", np.array([self.ay, self.roll_acc], dtype=float))
        object.__setattr__(self, "feeds", np.array([self.ay_feed, self.roll_acc_feed]))

    @classmethod
    def from_model(cls, a: np.ndarray, b: np.ndarray, speed: float) -> "OutputRows":
        """Rows from continuous A, B at ``speed``."""
        ay, ay_feed = model_ay_row(a, b, speed)
        return cls(ay, ay_feed, a[PHI_DOT].copy(), float(b[PHI_DOT]))


def channel_codes(names: Sequence[str], mounting: ImuMounting) -> np.ndarray:
    """Kernel codes (:mod:`roll_predictor.kernels.imu`) of channels ``names``; checked."""
    codes = []
    for name in names:
        if name not in _CODES:
            raise ValueError(f"unknown IMU channel {name!r}; known: {CHANNELS}")
        if name == "roll_rate" and not mounting.has_roll_rate:
            raise ValueError("a chassis-mounted IMU has no roll-rate channel")
        codes.append(_CODES[name])
    return np.array(codes, dtype=np.int64)


def channels(names: Sequence[str], mounting: ImuMounting, x: np.ndarray, delta: float,
             rows: OutputRows, bank: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Predicted values (biases excluded) and Jacobian (len(names) x n) of IMU channels.

    Args:
        names: channels among ``yaw_rate`` [rad/s], ``roll_rate`` [rad/s] and
            ``lateral_accel`` [m/s²].
        mounting: the IMU mounting.
        x: state ``[beta, r, phi_dot, phi, ...]`` (n entries, as the rows).
        delta: front road-wheel angle [rad].
        rows: output rows of the model at the current speed.
        bank: index of the road bank [rad] in ``x`` (its rate [rad/s] follows); None for a
            level road.
    """
    return imu.channels(channel_codes(names, mounting), mounting.code, mounting.lever_arm,
                        GRAVITY, np.ascontiguousarray(x, dtype=float), float(delta),
                        rows.stacked, rows.feeds, -1 if bank is None else bank)
