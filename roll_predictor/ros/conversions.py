"""Messages ↔ core types for the node: builds its output messages (pure functions, no node).

What the messages carry is computed without ROS in :mod:`roll_predictor.message_values`
(re-exported here for the node and its tests); this module only fills the message classes.
Conventions (REP-103, REP-145, MODEL.md): x forward, y left, z up; roll ``phi > 0`` is right
side down, i.e. a positive rotation about +x.
"""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelWithCovarianceStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, UInt8

from ..estimation.estimate import Estimate
from ..message_values import (  # noqa: F401  (re-exported: the node's and tests' one import)
    PREDICTION_FIELDS,
    PREDICTION_LABEL,
    ROLL_FIELDS,
    ROLL_LABEL,
    ROLL_MOMENT_ARM_FIELDS,
    ROLL_MOMENT_ARM_LABEL,
    UNKNOWN_VARIANCE,
    ImuStd,
    StateFields,
    covariance_known,
    imu_std,
    imu_vectors,
    is_zero_stamp,
    joint_position,
    odometry_speed,
    parse_prediction,
    parse_roll,
    parse_roll_moment_arm,
    pose_covariance,
    prediction_values,
    roll_moment_arm_values,
    roll_quaternion,
    roll_values,
    stamp_seconds,
    state_from_message,
    twist_covariance,
    twist_speed,
    unknown_covariance,
)
from ..pipeline import StepResult

ODOM_FRAME = "odom"

# Indices in a 6x6 ROS covariance (x, y, z, rot x, rot y, rot z) and in the filter state.
def seconds_stamp(t: float) -> Time:
    """Seconds → ``builtin_interfaces/Time`` (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def state_message(result: Estimate, stamp: Any, frame_id: str,
                  odom_frame: str = ODOM_FRAME, msg: Odometry | None = None) -> Odometry:
    """``nav_msgs/Odometry`` of an (active) estimate (:class:`StateFields`).

    ``pose.pose.orientation`` is the roll relative to the gravity-aligned frame alone (body
    roll plus road bank; pitch and yaw unknown, position zero and unknown); the twist, in
    ``child_frame_id = frame_id``, is ``linear.x = V``, ``linear.y = V tan(beta)``,
    ``angular.x = phi_dot``, ``angular.z = r``. ``msg``: an Odometry this function filled
    before, to fill again (the node's, made once: a message costs more to make than to fill).
    """
    fields = StateFields.of(result)
    msg = Odometry() if msg is None else msg
    msg.header.stamp = stamp
    msg.header.frame_id = odom_frame
    msg.child_frame_id = frame_id
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = fields.quaternion
    msg.pose.covariance = pose_covariance(result.roll_gravity_var).ravel()
    tw = msg.twist.twist
    tw.linear.x = fields.speed
    tw.linear.y = fields.lateral_velocity
    tw.angular.x = fields.roll_rate
    tw.angular.z = fields.yaw_rate
    msg.twist.covariance = twist_covariance(result.state, result.covariance,
                                            fields.speed).ravel()
    return msg


def lateral_acceleration_message(result: Estimate, stamp: Any, frame_id: str,
                                 msg: AccelWithCovarianceStamped | None = None
                                 ) -> AccelWithCovarianceStamped:
    """``AccelWithCovarianceStamped`` with ``accel.linear.y = a_y`` and its variance.

    Every other component is zero with :data:`UNKNOWN_VARIANCE`. ``msg``: one this function
    filled before, to fill again.
    """
    msg = AccelWithCovarianceStamped() if msg is None else msg
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.accel.accel.linear.y = float(result.ay)
    cov = unknown_covariance()
    cov[1, 1] = float(result.ay_var)
    msg.accel.covariance = cov.ravel()
    return msg


def prediction_message(result: StepResult, msg: Float64MultiArray | None = None
                       ) -> Float64MultiArray:
    """``std_msgs/Float64MultiArray`` of :func:`prediction_values`, labelled.

    ``msg``: one this function filled before, to fill again (likewise for the other labelled
    messages).
    """
    return _labelled_message(PREDICTION_LABEL, prediction_values(result), msg)


def _labelled_message(label: str, values: list[float], msg: Float64MultiArray | None = None
                      ) -> Float64MultiArray:
    """One-dimensional ``Float64MultiArray`` whose layout label names the fields."""
    if msg is None:
        n = len(values)
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=label, size=n, stride=n)]
    msg.data = values
    return msg


def roll_message(result: Estimate, msg: Float64MultiArray | None = None) -> Float64MultiArray:
    """``std_msgs/Float64MultiArray`` of :func:`roll_values` (body roll, bank), labelled."""
    return _labelled_message(ROLL_LABEL, roll_values(result), msg)


def roll_moment_arm_message(result: StepResult, msg: Float64MultiArray | None = None
                            ) -> Float64MultiArray:
    """``std_msgs/Float64MultiArray`` of :func:`roll_moment_arm_values`, labelled."""
    return _labelled_message(ROLL_MOMENT_ARM_LABEL, roll_moment_arm_values(result), msg)


def warning_message(level: int, msg: UInt8 | None = None) -> UInt8:
    """``std_msgs/UInt8`` warning level (0 none, 1 caution, 2 critical, 3 unavailable)."""
    msg = UInt8() if msg is None else msg
    msg.data = int(level)
    return msg
