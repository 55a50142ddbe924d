"""Values of the node's messages without the message classes: pure functions, no ROS imports.

Reads the fields of input messages (duck-typed: a ``sensor_msgs/Imu``, ``JointState``,
``Odometry`` or ``TwistStamped`` from rclpy or from rosbags' deserialiser alike) into seconds
and numpy vectors for :class:`roll_predictor.pipeline.RollPipeline`, and turns a
:class:`roll_predictor.pipeline.StepResult` into the values the output messages carry. The
node's message building (:mod:`roll_predictor.ros.conversions`) and the no-ROS paths (replay
``--fast``, ``evaluate --fast``, the survey, ``identify``) share these, so both give the same
numbers. Conventions (REP-103, REP-145, MODEL.md): x forward, y left, z up; roll ``phi > 0`` is
right side down, i.e. a positive rotation about +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from .estimation.estimate import Estimate
from .pipeline import StepResult

UNKNOWN_VARIANCE = 1.0e6

#: Fields of ``~/prediction`` (Float64MultiArray), in order; also ``layout.dim[0].label``.
PREDICTION_FIELDS: tuple[str, ...] = (
    "stamp", "ltr", "ltr_peak_predicted", "t_peak", "time_to_rollover",
    "exceedance_probability", "warning_level", "active")
PREDICTION_LABEL = ",".join(PREDICTION_FIELDS)

#: Fields of ``~/roll_moment_arm`` (Float64MultiArray, published only with load estimation
#: enabled), in order; also ``layout.dim[0].label``. Metres for h_s; the load-fraction fields
#: are kept in the layout and are NaN (the learner adapts the configured truck, no load cases).
ROLL_MOMENT_ARM_FIELDS: tuple[str, ...] = (
    "stamp", "roll_moment_arm", "roll_moment_arm_std", "load_fraction", "load_fraction_std")
ROLL_MOMENT_ARM_LABEL = ",".join(ROLL_MOMENT_ARM_FIELDS)

#: Fields of ``~/roll`` (Float64MultiArray, one message per active step, with ``~/state``),
#: in order; also ``layout.dim[0].label``. Radians and rad²; ``roll`` is the body roll on the
#: suspension relative to the road (what drives the load transfer), ``bank`` the road bank
#: (> 0 left side up), ``roll_gravity = roll + bank`` the roll relative to the gravity-aligned
#: frame (an INS's roll; the orientation of ``~/state``), each with its variance.
ROLL_FIELDS: tuple[str, ...] = (
    "stamp", "roll", "roll_variance", "bank", "bank_variance", "roll_gravity",
    "roll_gravity_variance")
ROLL_LABEL = ",".join(ROLL_FIELDS)

#: Parent frame of ``~/state`` (the twist and roll are given in ``child_frame_id``).
_VX, _VY, _VZ, _WX, _WY, _WZ = range(6)
_BETA, _R, _PHI_DOT, _PHI = range(4)


# --------------------------------------------------------------------------- time
def stamp_seconds(stamp: Any) -> float:
    """``builtin_interfaces/Time`` → seconds (float)."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def is_zero_stamp(stamp: Any) -> bool:
    """Whether a header stamp was left unset (0 s); the node then uses its clock."""
    return stamp.sec == 0 and stamp.nanosec == 0


# --------------------------------------------------------------------------- inputs
def imu_vectors(msg: Any) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Angular velocity [rad/s] and linear acceleration [m/s²] of a ``sensor_msgs/Imu``.

    Plain float triples (what :meth:`roll_predictor.pipeline.RollPipeline.estimate` takes
    fastest; any 3-vector will do there).
    """
    w, a = msg.angular_velocity, msg.linear_acceleration
    return (float(w.x), float(w.y), float(w.z)), (float(a.x), float(a.y), float(a.z))


def covariance_known(cov: Sequence[float]) -> bool:
    """Whether an Imu 3x3 covariance is given: not ``-1`` first, not all zeros, all finite."""
    values = list(map(float, cov))  # plain floats: this runs on every IMU message
    if len(values) != 9 or values[0] == -1.0 or not all(map(math.isfinite, values)):
        return False
    return any(values)  # a finite float is false only for +-0.0


def imu_std(msg: Any, rotation: np.ndarray) -> dict[str, float]:
    """Per-channel standard deviations from an Imu message's covariances, in vehicle axes.

    Each 3x3 covariance is rotated like its vector (``R C Rᵀ``, ``rotation`` from IMU to vehicle
    frame). Unknown covariances (see :func:`covariance_known`) and non-positive variances are
    left out, so the filter's ``filter.*_std`` parameters apply to those channels.
    """
    out: dict[str, float] = {}
    pairs = ((msg.angular_velocity_covariance, {"roll_rate": 0, "yaw_rate": 2}),
             (msg.linear_acceleration_covariance, {"lateral_accel": 1}))
    for cov, channels in pairs:
        if not covariance_known(cov):
            continue
        c = rotation @ np.asarray(cov, dtype=float).reshape(3, 3) @ rotation.T
        for name, i in channels.items():
            if c[i, i] > 0.0:
                out[name] = math.sqrt(c[i, i])
    return out


class ImuStd:
    """:func:`imu_std` that remembers the last message's covariances and their result.

    A sensor's covariances rarely change from one message to the next: equal ones give (a copy
    of) the stds worked out before, without the rotation and the checks.
    """

    def __init__(self, rotation: np.ndarray) -> None:
        self.rotation = rotation
        self._last: tuple[tuple, dict[str, float]] | None = None

    def __call__(self, msg: Any) -> dict[str, float]:
        key = (tuple(msg.angular_velocity_covariance), tuple(msg.linear_acceleration_covariance))
        last = self._last
        if last is None or last[0] != key:  # NaN never equals: worked out anew
            last = self._last = (key, imu_std(msg, self.rotation))
        return dict(last[1])


def joint_position(msg: Any, joint_name: str) -> float:
    """Position of ``joint_name`` in a ``sensor_msgs/JointState``; ``LookupError`` if absent."""
    names = list(msg.name)
    if joint_name not in names:
        raise LookupError(f"joint {joint_name!r} not in JointState (has {names})")
    i = names.index(joint_name)
    if i >= len(msg.position):
        raise LookupError(f"joint {joint_name!r} has no position")
    return float(msg.position[i])


def odometry_speed(msg: Any) -> float:
    """Forward speed [m/s] of a ``nav_msgs/Odometry``: ``twist.twist.linear.x`` (child frame)."""
    return float(msg.twist.twist.linear.x)


def twist_speed(msg: Any) -> float:
    """Forward speed [m/s] of a ``geometry_msgs/TwistStamped``: ``twist.linear.x``."""
    return float(msg.twist.linear.x)


# --------------------------------------------------------------------------- outputs
def roll_quaternion(phi: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``phi`` about +x (roll only)."""
    return math.sin(0.5 * phi), 0.0, 0.0, math.cos(0.5 * phi)


_UNKNOWN = np.diag(np.full(6, UNKNOWN_VARIANCE))
_UNKNOWN.flags.writeable = False
#: The estimated twist components and the state each maps from, and their 3x3 block of the
#: flattened 6x6 covariance (row-major).
_TWIST_MAP = ((_VY, _BETA), (_WX, _PHI_DOT), (_WZ, _R))
_TWIST_BLOCK = [6 * a + b for a, _ in _TWIST_MAP for b, _ in _TWIST_MAP]


def unknown_covariance() -> np.ndarray:
    """6x6 covariance with :data:`UNKNOWN_VARIANCE` on the diagonal (a new array)."""
    return _UNKNOWN.copy()


def twist_covariance(state: np.ndarray, cov: np.ndarray, speed: float) -> np.ndarray:
    """6x6 twist covariance: ``v_y = V tan(beta)``, ``w_x = phi_dot``, ``w_z = r``.

    ``beta`` is mapped through ``d(V tan beta)/d beta = V / cos² beta``; ``v_x`` (the measured
    speed), ``v_z`` and ``w_y`` are not estimated and get :data:`UNKNOWN_VARIANCE`. The
    Jacobian has one entry per estimated row, so ``J C Jᵀ`` is ``(j_a C_ab) j_b`` on those rows.
    """
    c = np.asarray(cov, dtype=float).tolist()
    gains = (speed / math.cos(state[_BETA]) ** 2, 1.0, 1.0)
    out = _UNKNOWN.copy()
    out.put(_TWIST_BLOCK, [ga * c[sa][sb] * gb for (_, sa), ga in zip(_TWIST_MAP, gains)
                           for (_, sb), gb in zip(_TWIST_MAP, gains)])
    return out


def pose_covariance(roll_variance: float) -> np.ndarray:
    """6x6 pose covariance: the (gravity-referenced) roll variance [rad²], the rest unknown."""
    out = _UNKNOWN.copy()
    out[3, 3] = roll_variance
    return out


@dataclass
class StateFields:
    """The values ``~/state`` carries for an estimate (what goes on the wire).

    ``speed = V`` [m/s] (``twist.linear.x``), ``lateral_velocity = V tan(beta)`` [m/s]
    (``twist.linear.y``), ``roll_rate`` and ``yaw_rate`` [rad/s] (``twist.angular.x/z``),
    ``quaternion`` (x, y, z, w) of the roll relative to the gravity-aligned frame, body roll
    plus road bank (``pose.pose.orientation``, as an INS gives the attitude's roll).
    """

    speed: float
    lateral_velocity: float
    roll_rate: float
    yaw_rate: float
    quaternion: tuple[float, float, float, float]

    @classmethod
    def of(cls, result: Estimate) -> StateFields:
        """Return the fields of an (active) step's estimate."""
        beta, r, phi_dot, _ = result.state.tolist()
        speed = float(result.speed)
        return cls(speed, speed * math.tan(beta), phi_dot, r,
                   roll_quaternion(result.roll_gravity))

    def decoded(self) -> dict[str, float]:
        """``beta, r, phi_dot, roll_gravity``, ``speed`` as a reader of ``~/state`` gets them."""
        qx, _, _, qw = self.quaternion
        speed = self.speed
        return {"beta": math.atan2(self.lateral_velocity, speed) if speed else 0.0,
                "r": self.yaw_rate, "phi_dot": self.roll_rate,
                "roll_gravity": 2.0 * math.atan2(qx, qw), "speed": speed}


def roll_values(result: Estimate) -> list[float]:
    """Values of :data:`ROLL_FIELDS` of an (active) step's estimate."""
    return [float(result.t), float(result.state[_PHI]), float(result.covariance[_PHI, _PHI]),
            float(result.bank), float(result.bank_var), float(result.roll_gravity),
            float(result.roll_gravity_var)]


def parse_roll(msg: Any) -> dict[str, float]:
    """Inverse of :func:`roll_message`: ``{field: value}`` using the layout label."""
    return _parse_labelled(msg, ROLL_FIELDS)


def prediction_values(result: StepResult) -> list[float]:
    """Values of :data:`PREDICTION_FIELDS` (NaN where there is no estimate or no crossing)."""
    pred = result.prediction
    nan = math.nan
    if pred is None:
        ltr, peak, t_peak, ttr, prob = nan, nan, nan, nan, nan
    else:
        ltr, peak, t_peak = pred.ltr_now, pred.ltr_peak, pred.t_peak
        ttr = nan if pred.time_to_rollover is None else pred.time_to_rollover
        prob = pred.exceedance_probability
    return [float(result.t), float(ltr), float(peak), float(t_peak), float(ttr), float(prob),
            float(result.published_level), 1.0 if result.active else 0.0]


def parse_prediction(msg: Any) -> dict[str, float]:
    """Inverse of :func:`prediction_message`: ``{field: value}`` using the layout label."""
    return _parse_labelled(msg, PREDICTION_FIELDS)


def _parse_labelled(msg: Any, default: Sequence[str]) -> dict[str, float]:
    labels = msg.layout.dim[0].label.split(",") if msg.layout.dim else list(default)
    return dict(zip(labels, (float(v) for v in msg.data)))


def roll_moment_arm_values(result: StepResult) -> list[float]:
    """Values of :data:`ROLL_MOMENT_ARM_FIELDS` of one step (NaN where not estimated)."""
    return [float(result.t), float(result.roll_moment_arm), float(result.roll_moment_arm_std),
            float(result.load_fraction), float(result.load_fraction_std)]


def parse_roll_moment_arm(msg: Any) -> dict[str, float]:
    """Inverse of :func:`roll_moment_arm_message`: ``{field: value}``."""
    return _parse_labelled(msg, ROLL_MOMENT_ARM_FIELDS)


def state_from_message(msg: Any) -> Mapping[str, float]:
    """``beta, r, phi_dot, roll_gravity`` and ``speed`` back from ``~/state`` (tests, tools)."""
    q = msg.pose.pose.orientation
    tw = msg.twist.twist
    return StateFields(tw.linear.x, tw.linear.y, tw.angular.x, tw.angular.z,
                       (q.x, q.y, q.z, q.w)).decoded()
