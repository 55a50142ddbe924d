"""Message ↔ core conversions, without a node or spinning."""

import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from roll_predictor.inputs import rotation_matrix  # noqa: E402
from roll_predictor.pipeline import StepResult  # noqa: E402
from roll_predictor.prediction.horizon import Prediction  # noqa: E402
from roll_predictor.ros import conversions as cv  # noqa: E402


def _result(active=True, ttr=1.25):
    state = np.array([0.01, 0.2, 0.05, 0.03])
    cov = np.diag([1e-4, 4e-4, 9e-4, 1.6e-3])
    cov[0, 1] = cov[1, 0] = 1e-5
    pred = Prediction(ltr_now=0.4, ltr_now_std=0.02, ltr_peak=0.95, t_peak=1.5,
                      time_to_rollover=ttr, exceedance_probability=0.7, limit="ltr",
                      t=np.zeros(2), ltr_mean=np.zeros(2), ltr_std=np.zeros(2),
                      roll_mean=np.zeros(2), roll_std=np.zeros(2), steer=np.zeros(2))
    return StepResult(t=12.5, active=active, state=state, covariance=cov, ay=2.5, ay_var=0.01,
                      ltr=0.4, prediction=pred if active else None, warning_level=1,
                      nis=1.0, accepted=("yaw_rate",), rejected=(), speed=20.0, steer=0.02,
                      bank=0.02, bank_var=4e-4, roll_bank_cov=-2e-4)


def test_stamps_round_trip():
    stamp = Time(sec=1234, nanosec=500_000_000)
    assert cv.stamp_seconds(stamp) == 1234.5
    back = cv.seconds_stamp(1234.5)
    assert (back.sec, back.nanosec) == (1234, 500_000_000)
    assert cv.is_zero_stamp(Time()) and not cv.is_zero_stamp(stamp)


def test_imu_vectors_and_covariance_rules():
    msg = Imu()
    msg.angular_velocity.x, msg.angular_velocity.z = 0.1, 0.3
    msg.linear_acceleration.y = 2.0
    omega, acc = cv.imu_vectors(msg)
    assert omega == (0.1, 0.0, 0.3) and acc == (0.0, 2.0, 0.0)
    eye = np.eye(3)
    assert cv.imu_std(msg, eye) == {}  # all zeros: unknown
    msg.angular_velocity_covariance = [-1.0] + [0.0] * 8
    assert cv.imu_std(msg, eye) == {}  # -1 first: unknown
    msg.angular_velocity_covariance = np.diag([1e-4, 4e-4, 9e-6]).ravel().tolist()
    msg.linear_acceleration_covariance = np.diag([0.01, 0.04, 0.09]).ravel().tolist()
    std = cv.imu_std(msg, eye)
    assert std == pytest.approx({"roll_rate": 0.01, "yaw_rate": 0.003, "lateral_accel": 0.2})
    msg.linear_acceleration_covariance = [math.nan] * 9
    assert "lateral_accel" not in cv.imu_std(msg, eye)


def test_covariance_known_rules():
    diag = [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-4]
    for cov in (diag, np.array(diag), tuple(diag), [0.0] * 8 + [5e-324], [-0.0] * 8 + [-1e-9],
                [-2.0] + [0.0] * 8):
        assert cv.covariance_known(cov), cov
    for cov in ([0.0] * 9, [-0.0] * 9, np.zeros(9), [-1.0] + diag[1:], diag[:8], diag + [0.0],
                [math.nan] + diag[1:], diag[:8] + [math.inf], diag[:8] + [-math.inf]):
        assert not cv.covariance_known(cov), cov


def test_imu_covariance_is_rotated_into_the_vehicle_frame():
    msg = Imu()
    msg.linear_acceleration_covariance = np.diag([0.01, 0.04, 0.09]).ravel().tolist()
    yawed = rotation_matrix(0.0, 0.0, math.pi / 2)  # IMU x points left
    assert cv.imu_std(msg, yawed)["lateral_accel"] == pytest.approx(0.1)


def test_joint_state_lookup():
    msg = JointState(name=["wheel", "steering"], position=[1.0, 0.05])
    assert cv.joint_position(msg, "steering") == 0.05
    with pytest.raises(LookupError):
        cv.joint_position(msg, "rudder")
    with pytest.raises(LookupError):
        cv.joint_position(JointState(name=["steering"], position=[]), "steering")


def test_roll_message_names_body_roll_bank_and_gravity_roll():
    msg = cv.roll_message(_result())
    assert msg.layout.dim[0].label == cv.ROLL_LABEL == (
        "stamp,roll,roll_variance,bank,bank_variance,roll_gravity,roll_gravity_variance")
    got = cv.parse_roll(msg)
    assert got == pytest.approx({"stamp": 12.5, "roll": 0.03, "roll_variance": 1.6e-3,
                                 "bank": 0.02, "bank_variance": 4e-4, "roll_gravity": 0.05,
                                 "roll_gravity_variance": 1.6e-3})


def test_speed_messages():
    odom = Odometry()
    odom.twist.twist.linear.x = 22.0
    tw = TwistStamped()
    tw.twist.linear.x = 21.0
    assert cv.odometry_speed(odom) == 22.0 and cv.twist_speed(tw) == 21.0


def test_state_message_round_trip_and_covariance():
    res = _result()
    stamp = Time(sec=12, nanosec=500_000_000)
    msg = cv.state_message(res, stamp, "base_link")
    assert msg.header.frame_id == "odom" and msg.child_frame_id == "base_link"
    assert msg.header.stamp == stamp
    back = cv.state_from_message(msg)
    assert [back[k] for k in ("beta", "r", "phi_dot")] == pytest.approx(res.state[:3].tolist())
    # The orientation is the attitude in the gravity-aligned frame: body roll plus bank.
    assert back["roll_gravity"] == pytest.approx(0.03 + 0.02)
    assert back["speed"] == 20.0
    pose = np.array(msg.pose.covariance).reshape(6, 6)
    twist = np.array(msg.twist.covariance).reshape(6, 6)
    assert pose[3, 3] == pytest.approx(1.6e-3 + 4e-4 - 4e-4)
    assert pose[0, 0] == cv.UNKNOWN_VARIANCE
    gain = 20.0 / math.cos(0.01) ** 2
    assert twist[1, 1] == pytest.approx(gain ** 2 * 1e-4)
    assert twist[1, 5] == pytest.approx(gain * 1e-5)
    assert twist[3, 3] == pytest.approx(9e-4) and twist[5, 5] == pytest.approx(4e-4)
    assert twist[0, 0] == cv.UNKNOWN_VARIANCE
    np.testing.assert_allclose(twist, twist.T)


def test_roll_quaternion_sign():
    x, y, z, w = cv.roll_quaternion(0.1)  # right side down = +rotation about +x
    assert x > 0 and y == z == 0 and x * x + w * w == pytest.approx(1.0)


def test_lateral_acceleration_message():
    msg = cv.lateral_acceleration_message(_result(), Time(sec=1), "base_link")
    cov = np.array(msg.accel.covariance).reshape(6, 6)
    assert msg.accel.accel.linear.y == 2.5 and cov[1, 1] == 0.01
    assert cov[0, 0] == cv.UNKNOWN_VARIANCE and msg.header.frame_id == "base_link"


def test_prediction_message_layout():
    msg = cv.prediction_message(_result())
    assert msg.layout.dim[0].label == ("stamp,ltr,ltr_peak_predicted,t_peak,time_to_rollover,"
                                       "exceedance_probability,warning_level,active")
    assert msg.layout.dim[0].size == len(msg.data) == 8
    values = cv.parse_prediction(msg)
    assert values == {"stamp": 12.5, "ltr": 0.4, "ltr_peak_predicted": 0.95, "t_peak": 1.5,
                      "time_to_rollover": 1.25, "exceedance_probability": 0.7,
                      "warning_level": 1.0, "active": 1.0}


def test_prediction_message_without_crossing_or_estimate():
    assert math.isnan(cv.parse_prediction(cv.prediction_message(_result(ttr=None)))
                      ["time_to_rollover"])
    values = cv.parse_prediction(cv.prediction_message(_result(active=False)))
    assert values["active"] == 0.0 and math.isnan(values["ltr"])
    assert cv.warning_message(2).data == 2


def test_imu_std_memo_follows_changed_covariances():
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yawed 90 deg
    stds, msg = cv.ImuStd(rotation), Imu()
    assert stds(msg) == cv.imu_std(msg, rotation) == {}
    msg.angular_velocity_covariance = np.diag([1e-4, 4e-4, 9e-6]).ravel().tolist()
    msg.linear_acceleration_covariance = np.diag([0.01, 0.04, 0.09]).ravel().tolist()
    first = stds(msg)
    assert first == cv.imu_std(msg, rotation) and first["lateral_accel"] == pytest.approx(0.1)
    first["roll_rate"] = -1.0  # a copy: the caller's to keep
    assert stds(msg) == cv.imu_std(msg, rotation)
    msg.linear_acceleration_covariance = [math.nan] * 9
    assert "lateral_accel" not in stds(msg) and "lateral_accel" not in stds(msg)
