"""Raw CDR decoding of the fast path's two hot input types, without building rosbags objects.

:data:`DECODERS` maps ``sensor_msgs/msg/Imu`` and ``std_msgs/msg/Float64`` to functions that
take one serialized message (``bytes``, or a buffer such as ``memoryview``: the 4-byte CDR
encapsulation header, then the body) and return a light message of named tuples carrying the
fields :func:`roll_predictor.bag.fast.message_sample` reads, with the same names and values
as the rosbags message (SI units as on the wire: rad/s, m/s², their variances, seconds and
nanoseconds of the stamp). They return None for any buffer they do not handle exactly as
rosbags does, so the caller falls back to rosbags (:func:`roll_predictor.bag.io.read_messages`
applies them only to rosbag2 connections whose definition of the type is ROS 2 Jazzy's):
anything but little-endian plain CDR (``00 01``), a size other than the exact size of the
message (rosbags also accepts up to 3 trailing bytes), an unterminated or non-UTF-8
``frame_id``.

Layout (alignment relative to the first byte after the encapsulation header): ``Imu`` =
``int32 sec, uint32 nanosec, uint32 len, frame_id (len bytes incl. the NUL)``, then 37
doubles aligned to 8: ``orientation[4], orientation_covariance[9], angular_velocity[3],
angular_velocity_covariance[9], linear_acceleration[3], linear_acceleration_covariance[9]``;
``Float64`` = one double.
"""

from __future__ import annotations

import struct
from typing import Any, Callable, NamedTuple

from .io import FLOAT64_TYPE, IMU_TYPE

_LE_CDR = b"\x00\x01"  # encapsulation: plain CDR, little endian
_HEADER = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length (incl. NUL)
_DOUBLES = struct.Struct("<37d")  # everything after the header, see the module docstring
_DOUBLE = struct.Struct("<d")
_new = tuple.__new__  # a named tuple from a tuple, without the keyword-argument __new__


class Time(NamedTuple):
    """``builtin_interfaces/Time``."""

    sec: int
    nanosec: int


class Header(NamedTuple):
    """``std_msgs/Header``."""

    stamp: Time
    frame_id: str


class Vector3(NamedTuple):
    """``geometry_msgs/Vector3``."""

    x: float
    y: float
    z: float


class Imu(NamedTuple):
    """The fields of ``sensor_msgs/Imu`` the fast path reads (covariances row-major 3x3)."""

    header: Header
    angular_velocity: Vector3
    angular_velocity_covariance: tuple[float, ...]
    linear_acceleration: Vector3
    linear_acceleration_covariance: tuple[float, ...]


class Float64(NamedTuple):
    """``std_msgs/Float64``."""

    data: float


def imu(raw: Any) -> Imu | None:
    """Decode a serialized ``sensor_msgs/Imu``; None if not exactly little-endian CDR."""
    if len(raw) < 16 or raw[:2] != _LE_CDR:
        return None
    head = _HEADER.unpack_from(raw, 4)
    end = 16 + head[2]  # after the frame_id's NUL
    start = 4 + ((end - 4 + 7) & -8)
    if head[2] < 1 or len(raw) != start + _DOUBLES.size or raw[end - 1] != 0:
        return None
    try:
        frame_id = bytes(raw[16:end - 1]).decode()
    except UnicodeDecodeError:
        return None
    v = _DOUBLES.unpack_from(raw, start)
    return _new(Imu, (_new(Header, (_new(Time, head[:2]), frame_id)), _new(Vector3, v[13:16]),
                      v[16:25], _new(Vector3, v[25:28]), v[28:37]))


def float64(raw: Any) -> Float64 | None:
    """Decode a serialized ``std_msgs/Float64``; None if not exactly little-endian CDR."""
    if len(raw) != 4 + _DOUBLE.size or raw[:2] != _LE_CDR:
        return None
    return _new(Float64, _DOUBLE.unpack_from(raw, 4))


#: ``{msgtype: decode}`` for :func:`roll_predictor.bag.io.read_messages`.
DECODERS: dict[str, Callable[[Any], Any]] = {IMU_TYPE: imu, FLOAT64_TYPE: float64}
