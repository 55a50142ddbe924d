"""Raw CDR decoding of the fast path's Imu and Float64 inputs (bag.cdr) against rosbags."""

import dataclasses
import math
import struct

import numpy as np
import pytest

pytest.importorskip("rclpy")  # the fast path's conversions import the ROS message packages

from rosbags.serde import SerdeError  # noqa: E402
from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # noqa: E402

from roll_predictor.bag import cdr, io  # noqa: E402
from roll_predictor.bag.fast import message_sample  # noqa: E402
from roll_predictor.inputs import rotation_matrix  # noqa: E402
from roll_predictor.model.vehicle import PRESETS  # noqa: E402
from roll_predictor.plant import simulate  # noqa: E402

NAMES = {io.IMU_TOPIC: "imu", io.STEERING_TOPIC: "steering", io.SPEED_TOPIC: "speed"}
ROTATION = rotation_matrix(0.02, -0.03, 0.5)  # covariances are really rotated (and mixed)
NAN, INF = math.nan, math.inf
FLOATS = (NAN, -0.0, INF, -INF, 5e-324, 1e308, 0.1)


@pytest.fixture(scope="module")
def sim():
    full = simulate("lane_change_80", PRESETS["paper_loaded"], seed=1)
    keep = {g: {k: v[getattr(full, g)["t"] <= 2.0] for k, v in getattr(full, g).items()}
            for g in ("truth", "imu", "steering", "speed_sensor")}
    return dataclasses.replace(full, **keep)


def _imu(store, ns, frame_id, gyro_cov, acc_cov, omega=(0.1, -0.2, 0.3), acc=(1.0, 2.0, 9.8),
         stamp=None):
    t = store.types
    sec, nanosec = divmod(ns, 10**9) if stamp is None else stamp
    vec = t["geometry_msgs/msg/Vector3"]
    return t[io.IMU_TYPE](
        header=t["std_msgs/msg/Header"](
            stamp=t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec), frame_id=frame_id),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.1, y=-0.2, z=0.3, w=0.9),
        orientation_covariance=np.full(9, 0.5),
        angular_velocity=vec(*map(float, omega)),
        angular_velocity_covariance=np.asarray(gyro_cov, dtype=float),
        linear_acceleration=vec(*map(float, acc)),
        linear_acceleration_covariance=np.asarray(acc_cov, dtype=float))


def _special_imus(store, ns):
    """Imu edge cases: every frame_id padding, covariance rule, special value and stamp."""
    rng = np.random.default_rng(7)
    zeros, unset = np.zeros(9), np.r_[-1.0, np.zeros(8)]
    diag = np.diag([1e-4, 4e-4, 9e-6]).ravel()
    full = rng.normal(size=(3, 3))
    full = (full @ full.T).ravel() * 1e-3  # off-diagonal terms
    extreme = np.diag([5e-324, 1e-300, 1e300]).ravel()
    covariances = [(diag, full), (zeros, unset), (full, diag), (unset, zeros),
                   (-0.0 * diag, extreme), (diag, np.r_[diag[:8], INF]),
                   (np.r_[NAN, diag[1:]], full), (-diag, diag), (full, full)]
    # frame_id lengths 0..8 (all paddings before the doubles), a long and a multi-byte one
    for i, frame_id in enumerate(["abcdefgh"[:n] for n in range(9)]
                                 + ["imu_link_long_name", "ïmu_ünicode"]):
        gyro_cov, acc_cov = covariances[i % len(covariances)]
        omega, acc = rng.normal(size=3), rng.normal(size=3) * 3.0
        yield _imu(store, ns, frame_id, gyro_cov, acc_cov, omega, acc)
    yield _imu(store, ns, "zero_stamp", diag, diag, stamp=(0, 0))
    yield _imu(store, ns, "nanosec_only", diag, diag, stamp=(0, 5))
    yield _imu(store, ns, "negative", diag, diag, stamp=(-3, 999_999_999))
    yield _imu(store, ns, "nan", full, diag, omega=(NAN, 0.1, -0.0), acc=(INF, -INF, NAN))


def _bag(sim, path, storage):
    """Write the simulated bag's inputs, then Imu and Float64 edge cases.

    Returns the path and the receive times of the messages the decoder must leave to rosbags.
    """
    source = io.write_simulation(sim, path.with_name(path.name + "_sim"), storage)
    fallback = set()
    with io.BagWriter(path, storage) as bag:
        store = bag.store

        def write(topic, msgtype, ns, msg, little_endian=True, trailing=0):
            raw = bytes(store.serialize_cdr(msg, msgtype, little_endian=little_endian))
            bag.write(topic, msgtype, ns, raw + b"\0" * trailing)
            if not little_endian or trailing:
                fallback.add(ns)

        for topic, msgtype, ns, raw in io.read_messages(source):
            bag.write(topic, msgtype, ns, raw)
        for msg in _special_imus(store, ns):
            write(io.IMU_TOPIC, io.IMU_TYPE, ns := ns + 10**6, msg)
        for value in FLOATS:
            for topic in (io.STEERING_TOPIC, io.SPEED_TOPIC):
                write(topic, io.FLOAT64_TYPE, ns := ns + 10**6,
                      store.types[io.FLOAT64_TYPE](data=value))
        # rosbags reads these but the decoder does not: big-endian CDR, 1 to 3 trailing bytes
        for topic, msgtype, msg in [(io.IMU_TOPIC, io.IMU_TYPE, next(_special_imus(store, ns))),
                                    (io.SPEED_TOPIC, io.FLOAT64_TYPE,
                                     store.types[io.FLOAT64_TYPE](data=1.5))]:
            write(topic, msgtype, ns := ns + 10**6, msg, little_endian=False)
            for trailing in (1, 3):
                write(topic, msgtype, ns := ns + 10**6, msg, trailing=trailing)
    return path, fallback


def _bits(values):
    return struct.pack(f"<{len(values)}d", *map(float, values))


def _fields(msg):
    """Everything the decoder gives, as exact bytes (NaN payloads and -0.0 included)."""
    if not hasattr(msg, "header"):
        return _bits([msg.data])
    h, w, a = msg.header, msg.angular_velocity, msg.linear_acceleration
    return (h.stamp.sec, h.stamp.nanosec, h.frame_id, _bits([w.x, w.y, w.z, a.x, a.y, a.z]),
            _bits(msg.angular_velocity_covariance), _bits(msg.linear_acceleration_covariance))


def _sample_bits(sample):
    t, value = sample
    if not isinstance(value, tuple):
        return type(value), _bits([t, value])
    omega, acc, std = value
    return (_bits([t]), [type(v) for v in (*omega, *acc)], _bits(omega), _bits(acc),
            [(k, type(v), _bits([v])) for k, v in std.items()])


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_raw_decode_equals_rosbags(sim, tmp_path, storage):
    path, fallback = _bag(sim, tmp_path / "edge", storage)
    reference = io.read_messages(path, NAMES, deserialize=True)
    decoded = io.read_messages(path, NAMES, deserialize=True, decoders=cdr.DECODERS)
    n_raw = 0
    for (topic, msgtype, ns, ref), (*key, msg) in zip(reference, decoded, strict=True):
        assert key == [topic, msgtype, ns]
        assert isinstance(msg, (cdr.Imu, cdr.Float64)) == (ns not in fallback), (topic, ns)
        n_raw += ns not in fallback
        assert _fields(msg) == _fields(ref)
        samples = [message_sample(NAMES[topic], msgtype, m, ns, "steer", ROTATION)
                   for m in (msg, ref)]
        assert _sample_bits(samples[0]) == _sample_bits(samples[1])
    n_sim = len(sim.imu["t"]) + len(sim.steering["t"]) + len(sim.speed_sensor["t"])
    assert len(fallback) == 6
    assert n_raw == n_sim + len(list(_special_imus(io.typestore(), 1))) + 2 * len(FLOATS)


def test_edge_cases_cover_the_covariance_rules():
    stds = [set(message_sample("imu", io.IMU_TYPE, msg, 1, "", ROTATION)[1][2])
            for msg in _special_imus(io.typestore(), 10**9)]
    assert set() in stds and {"roll_rate", "yaw_rate", "lateral_accel"} in stds
    assert {"roll_rate", "yaw_rate"} in stds and {"lateral_accel"} in stds


def test_invalid_buffers_fall_back_to_rosbags_error():
    store = io.typestore()

    def imu(frame_id):
        msg = _imu(store, 10**9, frame_id, np.zeros(9), np.zeros(9))
        return bytes(store.serialize_cdr(msg, io.IMU_TYPE))

    good, named = imu(""), imu("ab")  # frame_id bytes from offset 16, '' is the NUL alone
    bad = {
        "truncated": good[:-1],
        "short": good[:10],
        "trailing_4": good + b"\0" * 4,
        "encapsulation": b"\x01\x01" + good[2:],
        "xcdr2": b"\x00\x07" + good[2:],
        "no_terminator": good[:16] + b"x" + good[17:],
        "zero_length": good[:12] + struct.pack("<I", 0) + good[16:],
        "huge_length": good[:12] + struct.pack("<I", 2**32 - 1) + good[16:],
        "not_utf8": named[:16] + b"\xff" + named[17:],
    }
    for name, raw in bad.items():
        assert cdr.imu(raw) is None, name
        with pytest.raises(SerdeError):  # so the fallback raises what rosbags raises
            store.deserialize_cdr(raw, io.IMU_TYPE)
    assert cdr.imu(memoryview(named)) == cdr.imu(named) is not None
    f64 = bytes(store.serialize_cdr(store.types[io.FLOAT64_TYPE](data=3.0), io.FLOAT64_TYPE))
    assert cdr.float64(f64) == cdr.float64(memoryview(f64)) == (3.0,)
    for raw in (f64[:-1], f64 + b"\0" * 4, b"\x01\x01" + f64[2:], b""):
        assert cdr.float64(raw) is None
        with pytest.raises(SerdeError):
            store.deserialize_cdr(raw, io.FLOAT64_TYPE)


def test_truncated_message_raises_as_without_decoders(tmp_path):
    store = io.typestore()
    with io.BagWriter(tmp_path / "bad", "mcap") as bag:
        bag.write_message(io.SPEED_TOPIC, 1, store.types[io.FLOAT64_TYPE](data=1.0))
        raw = bytes(store.serialize_cdr(next(_special_imus(store, 2)), io.IMU_TYPE))
        bag.write(io.IMU_TOPIC, io.IMU_TYPE, 2, raw[:-8])
    errors = []
    for decoders in (None, cdr.DECODERS):
        messages = io.read_messages(tmp_path / "bad", deserialize=True, decoders=decoders)
        assert next(messages)[3].data == 1.0
        with pytest.raises(Exception) as info:
            next(messages)
        errors.append((type(info.value), str(info.value)))
    assert errors[0] == errors[1] and "sensor_msgs/msg/Imu" in errors[0][1]


def test_non_standard_definition_is_not_raw_decoded(tmp_path):
    custom = get_typestore(Stores.EMPTY)  # a "std_msgs/Float64" of two float32: 12 bytes too
    custom.register(get_types_from_msg("float32 data\nfloat32 pad", io.FLOAT64_TYPE))
    with io.BagWriter(tmp_path / "custom", "mcap") as bag:
        bag.store = custom
        bag.write_message(io.SPEED_TOPIC, 1, custom.types[io.FLOAT64_TYPE](data=1.5, pad=0.0))
    (*_, raw), = io.read_messages(tmp_path / "custom")
    assert cdr.float64(raw).data != 1.5  # what decoding it as Jazzy's Float64 would give
    (*_, msg), = io.read_messages(tmp_path / "custom", deserialize=True, decoders=cdr.DECODERS)
    assert not isinstance(msg, cdr.Float64) and msg.data == 1.5
