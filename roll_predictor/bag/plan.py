"""Which bag topics feed which node input: remaps, types, missing inputs (no rclpy, no rosbags).

Both replay paths use one :class:`ReplayPlan`, so the fast path reads exactly the messages the
node path publishes. ``--remap FROM:=TO`` renames the bag topic ``FROM`` to ``TO`` before
matching (as ``ros2 bag play --remap`` does); names without a leading ``/`` are taken from
the root namespace. Bag topics that are not inputs after remapping are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from .. import params
from ..configs import Configs
from . import io

#: Resolved names of the node's default (relative) input topics, default namespace.
INPUT_TOPICS: dict[str, str] = {"imu": io.IMU_TOPIC, "steering": io.STEERING_TOPIC,
                                "speed": io.SPEED_TOPIC}

#: Message type of each input for each value of ``steering.type`` / ``speed.type``.
STEERING_TYPES = {"float64": io.FLOAT64_TYPE, "joint_state": "sensor_msgs/msg/JointState"}
SPEED_TYPES = {"float64": io.FLOAT64_TYPE, "odometry": "nav_msgs/msg/Odometry",
               "twist_stamped": "geometry_msgs/msg/TwistStamped"}


class MissingInputError(ValueError):
    """A node input topic is missing from the bag or has the wrong type."""


def absolute(name: str) -> str:
    """Topic name with a leading ``/`` (relative names resolve in the root namespace)."""
    return name if name.startswith("/") else "/" + name


def parse_remaps(remaps: Iterable[str]) -> dict[str, str]:
    """``["FROM:=TO", ...]`` → ``{"/FROM": "/TO"}``; ``ValueError`` on a malformed rule."""
    out: dict[str, str] = {}
    for rule in remaps:
        source, sep, target = rule.partition(":=")
        if not sep or not source or not target:
            raise ValueError(f"remap {rule!r} must look like FROM:=TO")
        out[absolute(source)] = absolute(target)
    return out


def input_types(values: Mapping[str, Any]) -> dict[str, str]:
    """Message type the node expects on each input for the (checked) parameter ``values``."""
    return {"imu": io.IMU_TYPE, "steering": STEERING_TYPES[values["steering.type"]],
            "speed": SPEED_TYPES[values["speed.type"]]}


@dataclass(frozen=True)
class ReplayPlan:
    """What to replay.

    Attributes:
        bag: the bag directory.
        flat: the checked node parameters (every parameter, defaults completed).
        sources: ``{bag topic: input name}`` of the topics that are played.
        types: ``{input name: message type}``.
        ignored: bag topics that are not inputs (after remapping).
        info: the bag's topics, counts and time span.
        configs: the core configurations of ``flat``.
    """

    bag: Path
    flat: dict[str, Any]
    sources: dict[str, str]
    types: dict[str, str]
    ignored: tuple[str, ...]
    info: io.BagInfo
    configs: Configs

    @property
    def message_count(self) -> int:
        """Number of input messages to play."""
        return sum(self.info.counts[topic] for topic in self.sources)


def load_parameters(paths: Sequence[str | Path] = ()) -> dict[str, Any]:
    """Return checked flat node parameters from ROS params YAML files, applied in order."""
    flat = params.flat_parameters_from_yaml(paths)
    unknown = params.unknown_parameters(flat)
    if unknown:
        raise ValueError(f"unknown parameters {params.unknown_parameters_text(unknown)} in "
                         f"{[str(p) for p in paths]}")
    values = params.checked_parameters(flat)
    params.configs_from_parameters(values)  # cross-field rules
    return values


def make_plan(bag: str | Path, flat: Mapping[str, Any], remaps: Iterable[str] = ()
              ) -> ReplayPlan:
    """Match the bag's topics to the node inputs; ``MissingInputError`` names what is missing."""
    info = io.bag_info(bag)
    rules = parse_remaps(remaps)
    played = {rules.get(topic, topic): topic for topic in info.topics}
    types = input_types(flat)
    sources, problems = {}, []
    for name, topic in INPUT_TOPICS.items():
        source = played.get(topic)
        if source is None:
            problems.append(f"no {name} topic {topic} ({types[name]})")
        elif info.topics[source] != types[name]:
            problems.append(f"{name} topic {source} is {info.topics[source]}, expected "
                            f"{types[name]}")
        else:
            sources[source] = name
    if problems:
        raise MissingInputError(
            f"bag {bag}: {'; '.join(problems)}; the bag has {sorted(info.topics)} "
            "(use --remap FROM:=TO, or steering.type / speed.type in --params)")
    ignored = tuple(sorted(t for t in info.topics if t not in sources))
    return ReplayPlan(Path(bag), dict(flat), sources, types, ignored, info,
                      params.configs_from_parameters(flat))
