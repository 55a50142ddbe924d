"""Rosbag2 reading and writing (the only module of the package that imports rosbags).

Simulated bags (:func:`write_simulation`) hold the node's default inputs and the plant's truth:

===========================  ============================  ====================================
topic                        type                          content
===========================  ============================  ====================================
``/imu/data``                sensor_msgs/msg/Imu           IMU samples; header stamp = sample
                                                           time, ``frame_id`` ``imu_link``;
                                                           covariances unknown (zeros,
                                                           ``orientation_covariance[0] = -1``)
``/vehicle/steering_angle``  std_msgs/msg/Float64          measured road-wheel angle [rad]
``/vehicle/speed``           std_msgs/msg/Float64          measured forward speed [m/s]
``/truth/state``             std_msgs/msg/Float64MultiArray truth per IMU sample, fields in
                                                           ``layout.dim[0].label`` =
                                                           :data:`TRUTH_LABEL`
===========================  ============================  ====================================

Every message's receive timestamp is its sample time (``start_time`` + plant time, ns), so the
steering and speed signals keep their own rates and offsets (CAN-like) and ``ros2 bag play
--clock`` replays them with the right node-clock stamps.
"""

from __future__ import annotations

import sqlite3
import struct
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag1 import ReaderError as Rosbag1ReaderError
from rosbags.rosbag2 import ReaderError as Rosbag2ReaderError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

#: Storage plugins by the name used on the command line.
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}

#: Rosbag2 metadata version written (what ROS 2 Jazzy's rosbag2 writes and plays).
BAG_VERSION = 8

#: Default first sample time of a simulated bag [s] (a zero stamp would mean "unset").
START_TIME = 1000.0

IMU_TOPIC = "/imu/data"
STEERING_TOPIC = "/vehicle/steering_angle"
SPEED_TOPIC = "/vehicle/speed"
TRUTH_TOPIC = "/truth/state"

IMU_TYPE = "sensor_msgs/msg/Imu"
FLOAT64_TYPE = "std_msgs/msg/Float64"
ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"

#: Fields of ``/truth/state`` (SI units, radians): IMU stamp [s], side slip beta, yaw rate,
#: roll rate, roll, lateral acceleration a_y, LTR from the wheel loads, wheel lift (0/1),
#: true road-wheel angle, speed, road bank.
TRUTH_FIELDS: tuple[str, ...] = ("stamp", "beta", "yaw_rate", "roll_rate", "roll", "ay", "ltr",
                                 "wheel_lift", "steer", "speed", "bank")
TRUTH_LABEL = ",".join(TRUTH_FIELDS)

_IMU_FRAME = "imu_link"
_NS = 1_000_000_000


def typestore() -> Any:
    """Return the ROS 2 Jazzy message type store."""
    return get_typestore(Stores.ROS2_JAZZY)


def to_ns(t: float, start_ns: int) -> int:
    """Bag time [ns] of plant time ``t`` [s] after ``start_ns``."""
    return start_ns + int(round(t * 1e9))


def ns_seconds(ns: int) -> float:
    """Nanoseconds to seconds exactly as the node converts its clock and header stamps."""
    sec, nanosec = divmod(int(ns), _NS)
    return float(sec) + 1e-9 * float(nanosec)


class BagWriter:
    """Write serialized (CDR) messages to a new bag; connections are added on first use.

    Args:
        path: the bag directory to create (must not exist).
        storage: ``mcap`` or ``sqlite3``.
    """

    def __init__(self, path: str | Path, storage: str = "mcap") -> None:
        if storage not in STORAGES:
            raise ValueError(f"storage {storage!r} must be one of {sorted(STORAGES)}")
        path = Path(path)
        if path.exists():
            raise ValueError(f"{path} exists already; rosbag2 writes new bags only")
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.store = typestore()
        self._writer = Writer(path, version=BAG_VERSION, storage_plugin=STORAGES[storage])
        self._connections: dict[str, Any] = {}
        self._writer.open()

    def write(self, topic: str, msgtype: str, timestamp: int, data: bytes) -> None:
        """Write one CDR message received at ``timestamp`` [ns]."""
        conn = self._connections.get(topic)
        if conn is None:
            conn = self._writer.add_connection(topic, msgtype, typestore=self.store)
            self._connections[topic] = conn
        self._writer.write(conn, int(timestamp), data)

    def write_message(self, topic: str, timestamp: int, msg: Any) -> None:
        """Serialize a rosbags message object and write it."""
        msgtype = msg.__msgtype__
        self.write(topic, msgtype, timestamp, self.store.serialize_cdr(msg, msgtype))

    def close(self) -> None:
        """Finish the bag (writes metadata.yaml)."""
        self._writer.close()

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------- simulation
def _stamp(store: Any, ns: int) -> Any:
    sec, nanosec = divmod(ns, _NS)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def _imu_message(store: Any, ns: int, omega: np.ndarray, acc: np.ndarray) -> Any:
    t = store.types
    vec, zeros = t["geometry_msgs/msg/Vector3"], np.zeros(9)
    no_orientation = zeros.copy()
    no_orientation[0] = -1.0
    return t[IMU_TYPE](
        header=t["std_msgs/msg/Header"](stamp=_stamp(store, ns), frame_id=_IMU_FRAME),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=no_orientation,
        angular_velocity=vec(x=float(omega[0]), y=float(omega[1]), z=float(omega[2])),
        angular_velocity_covariance=zeros,
        linear_acceleration=vec(x=float(acc[0]), y=float(acc[1]), z=float(acc[2])),
        linear_acceleration_covariance=zeros)


def labelled_array(store: Any, label: str, values: Iterable[float]) -> Any:
    """``std_msgs/Float64MultiArray`` with ``layout.dim[0].label`` = ``label``."""
    data = np.asarray(list(values), dtype=np.float64)
    t = store.types
    dim = t["std_msgs/msg/MultiArrayDimension"](label=label, size=data.size, stride=data.size)
    layout = t["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
    return t[ARRAY_TYPE](layout=layout, data=data)


def _truth_rows(truth: Mapping[str, np.ndarray], start_ns: int) -> Iterator[tuple[int, list]]:
    for i, t in enumerate(truth["t"]):
        ns = to_ns(float(t), start_ns)
        values = [ns_seconds(ns)] + [float(truth[k][i]) for k in TRUTH_FIELDS[1:]]
        yield ns, values


def write_simulation(result: Any, path: str | Path, storage: str = "mcap",
                     start_time: float = START_TIME) -> Path:
    """Write a :class:`roll_predictor.plant.SimulationResult` as a bag (see module docstring).

    Args:
        result: the simulated run.
        path: bag directory to create.
        storage: ``mcap`` or ``sqlite3``.
        start_time: bag time [s] of plant time 0 (> 0: a zero stamp means "unset").

    Returns:
        The bag path.
    """
    from ..offline import events

    if not start_time > 0.0:
        raise ValueError(f"start_time = {start_time} s must be > 0 (a zero stamp is unset)")
    start_ns = int(round(start_time * 1e9))
    with BagWriter(path, storage) as bag:
        store = bag.store
        truth = _truth_rows(result.truth, start_ns)
        pending = next(truth, None)
        topics = {"steering": STEERING_TOPIC, "speed": SPEED_TOPIC}
        for t, name, value in events(result):
            ns = to_ns(t, start_ns)
            while pending is not None and pending[0] < ns:
                bag.write_message(TRUTH_TOPIC, pending[0],
                                  labelled_array(store, TRUTH_LABEL, pending[1]))
                pending = next(truth, None)
            if name == "imu":
                bag.write_message(IMU_TOPIC, ns, _imu_message(store, ns, *value))
            else:
                bag.write_message(topics[name], ns, store.types[FLOAT64_TYPE](data=value))
        while pending is not None:
            bag.write_message(TRUTH_TOPIC, pending[0],
                              labelled_array(store, TRUTH_LABEL, pending[1]))
            pending = next(truth, None)
    return Path(path)


# --------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class BagInfo:
    """Topics of a bag: ``{topic: msgtype}``, ``{topic: count}``, start and end [ns]."""

    path: Path
    topics: dict[str, str]
    counts: dict[str, int]
    start: int
    end: int

    @property
    def duration(self) -> float:
        """Bag duration [s]."""
        return (self.end - self.start) * 1e-9


class BagReadError(ValueError):
    """A bag that exists but cannot be read: corrupt, truncated or not a rosbag."""


#: What rosbags (and sqlite3, struct under it) raise on a bag it cannot parse (garbage in an
#: mcap record's length field makes an ``OverflowError`` or ``MemoryError`` of its buffer).
READ_ERRORS = (AnyReaderError, Rosbag1ReaderError, Rosbag2ReaderError, SerdeError,
               sqlite3.DatabaseError, struct.error, EOFError, OverflowError, MemoryError)


@contextmanager
def _reader(path: str | Path) -> Iterator[AnyReader]:
    """Open reader of a bag; a corrupt one raises :class:`BagReadError` (one line)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"bag {path} does not exist")
    if path.is_dir() and not (path / "metadata.yaml").exists():
        what = "is empty" if not any(path.iterdir()) else "has no metadata.yaml"
        raise BagReadError(f"bag directory {path} {what}: not a rosbag2 bag (ros2 bag record "
                           f"writes metadata.yaml and the storage files there)")
    try:
        with AnyReader([path], default_typestore=typestore()) as reader:
            yield reader
    except READ_ERRORS as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise BagReadError(f"bag {path} cannot be read ({type(exc).__name__}): {reason}"
                           ) from exc


def bag_info(path: str | Path) -> BagInfo:
    """Topics, types, message counts and time span of a bag."""
    with _reader(path) as reader:
        topics, counts = {}, {}
        for conn in reader.connections:
            topics[conn.topic] = conn.msgtype
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        return BagInfo(Path(path), topics, counts, reader.start_time, reader.end_time)


def _standard_type(reader: AnyReader, msgtype: str) -> bool:
    """Whether ``reader`` holds CDR messages of ``msgtype`` as ROS 2 Jazzy defines it."""
    if not reader.is2:
        return False
    try:
        return reader.typestore.hash_rihs01(msgtype) == typestore().hash_rihs01(msgtype)
    except KeyError:  # a type (or a field's type) the bag or the store does not define
        return False


def read_messages(path: str | Path, topics: Iterable[str] | None = None,
                  deserialize: bool = False,
                  decoders: Mapping[str, Callable[[bytes], Any]] | None = None
                  ) -> Iterator[tuple[str, str, int, Any]]:
    """Yield ``(topic, msgtype, timestamp [ns], message)`` in bag order.

    ``message`` is the raw CDR bytes, or a rosbags message object with ``deserialize``.
    Only ``topics`` (all when None) are read. ``decoders`` (``{msgtype: decode}``, e.g.
    :data:`.cdr.DECODERS`) take the place of both for the types they name, in rosbag2 bags
    whose definition of the type is ROS 2 Jazzy's: ``decode(raw)`` is the message, or None for
    a buffer it does not handle, which is then yielded as without ``decoders``.

    A bag that yields fewer messages of ``topics`` than its own index (metadata) counts raises
    :class:`BagReadError` at the end: data lost inside a corrupt file is never a short but
    complete-looking recording.
    """
    with _reader(path) as reader:
        wanted = None if topics is None else set(topics)
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not conns:  # rosbags reads every connection when given none
            return
        decoders = decoders or {}
        decode = {c.id: decoders[c.msgtype] for c in conns
                  if c.msgtype in decoders and _standard_type(reader, c.msgtype)}
        expected, read = sum(c.msgcount for c in conns), 0
        for conn, timestamp, raw in reader.messages(connections=conns):
            fn = decode.get(conn.id)
            msg = None if fn is None else fn(raw)
            if msg is None:
                msg = reader.deserialize(raw, conn.msgtype) if deserialize else raw
            read += 1
            yield conn.topic, conn.msgtype, timestamp, msg
        if read < expected:
            topics = ", ".join(sorted({c.topic for c in conns}))
            raise BagReadError(f"bag {path} read short: {read} of the {expected} messages its "
                               f"index counts on {topics} (corrupt or truncated storage)")


def labelled_fields(msg: Any) -> list[str]:
    """Field names of a labelled ``Float64MultiArray`` (``layout.dim[0].label``)."""
    return msg.layout.dim[0].label.split(",") if msg.layout.dim else []


def read_truth(path: str | Path, topic: str = TRUTH_TOPIC) -> dict[str, np.ndarray] | None:
    """Truth arrays (``t`` [s] and the labelled fields) from ``topic``; None if absent."""
    rows, names = [], None
    for _, msgtype, _, msg in read_messages(path, [topic], deserialize=True):
        if msgtype != ARRAY_TYPE:
            raise ValueError(f"{topic} is {msgtype}, expected {ARRAY_TYPE}")
        names = names or labelled_fields(msg)
        rows.append(np.asarray(msg.data, dtype=float))
    if names is None:
        return None
    table = np.vstack(rows) if rows else np.empty((0, len(names)))
    out = {name: table[:, i] for i, name in enumerate(names)}
    out["t"] = out.pop("stamp")
    return out


def read_truth_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Truth arrays from a CSV with a header row (``t`` or ``stamp`` [s] in the bag's time)."""
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    out = {name: table[:, i] for i, name in enumerate(header)}
    if "t" not in out and "stamp" in out:
        out["t"] = out.pop("stamp")
    if "t" not in out:
        raise ValueError(f"{path}: truth CSV needs a 't' column [s]")
    return out

