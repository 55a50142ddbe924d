"""The node's parameter table and the flat-parameter → core-configuration conversion (no rclpy).

One table, :func:`parameter_table`, describes every ROS parameter of the ``roll_predictor`` node:
name, type, default, allowed range or choices, unit, description, whether it is read-only
(structural: fixed at start-up) and so whether it can change at run time. It is built
generically from the ``setting(...)`` declarations of the configuration dataclasses
(:mod:`roll_predictor.ranges`): the six of :class:`~roll_predictor.configs.Configs`, with their
nested ``ImuMounting`` and ``FilterNoise``, and the node's own :class:`NodeConfig`. The one
parameter that is no field is ``vehicle_preset``: it selects the defaults of ``vehicle.*``.

How to add a parameter: declare the field with ``setting(...)`` in its configuration dataclass
(see :mod:`roll_predictor.ranges` for the example and the options), e.g.::

    max_gap: float = setting(
        "an IMU gap longer than this re-initialises the filter", "s", 0.001, 60.0, default=0.5)

and regenerate ``config/roll_predictor.yaml`` (``python -m roll_predictor.params yaml >
config/roll_predictor.yaml``) and the README table (``python -m roll_predictor.params
markdown``). Nothing here changes: the table, descriptors, YAML, README table and
:func:`configs_from_parameters` follow the declaration.

Table order: by name section (:data:`SECTIONS`; sections not listed follow in declaration
order), within a section the settings of nested configurations first, then by source in data
flow order (node, vehicle, inputs, estimator, prediction, warning, load estimation), then in
field order.

The same table serves the node (descriptors, set-time validation), the README and the offline
replay, which configures the identical core from YAML with :func:`flat_parameters_from_yaml` and
:func:`configs_from_parameters` (a :class:`~roll_predictor.configs.Configs`).
"""

from __future__ import annotations

import difflib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

import yaml

from .configs import CONFIG_GROUPS, Configs
from .learning.settings import LoadEstimationConfig
from .model.vehicle import DEFAULT_PRESET, PRESETS
from .model.vehicle import preset as vehicle_preset
from .model.vehicle import ros_parameters as vehicle_ros_parameters
from .pipeline import check_min_speeds
from .ranges import (
    Setting,
    check_settings,
    declaration,
    nested,
    parameter_name,
    setting,
    settings,
)

#: Parameter types (the ROS ``ParameterType`` they map to in ``ros/parameters.py``).
TYPES: tuple[str, ...] = ("bool", "integer", "double", "string", "double_array")

STEERING_TYPES: tuple[str, ...] = ("float64", "joint_state")
SPEED_TYPES: tuple[str, ...] = ("float64", "odometry", "twist_stamped")

#: Groups of parameters: the :class:`~roll_predictor.configs.Configs` field each one feeds, or
#: ``node`` (:class:`NodeConfig`).
GROUPS: tuple[str, ...] = CONFIG_GROUPS + ("node",)

#: Order of the name sections (first dotted component, or the whole undotted name) in the table.
SECTIONS: tuple[str, ...] = (
    "vehicle_preset", "vehicle", "imu", "filter", "prediction", "warning", "steering", "speed",
    "input_timeout", "max_gap", "backward_jump", "plausibility", "load_estimation",
    "diagnostics_period", "frame_id")

#: Sources of the table in data-flow order (see the module docstring).
_SOURCE_ORDER: tuple[str, ...] = ("node", "vehicle", "inputs", "estimator", "prediction",
                                  "warning", "load_estimation")


@dataclass(frozen=True)
class NodeConfig:
    """The node's own parameters: input message types, output frame, diagnostics period."""

    PREFIX = ""

    steering_type: str = setting(
        "message type on vehicle/steering_angle: std_msgs/Float64 or sensor_msgs/JointState",
        choices=STEERING_TYPES, name="steering.type", read_only=True, default="float64")
    steering_joint_name: str = setting(
        "JointState joint whose position is the steering angle (steering.type joint_state)",
        name="steering.joint_name", default="steering")
    speed_type: str = setting(
        "message type on vehicle/speed: std_msgs/Float64, nav_msgs/Odometry "
        "(twist.twist.linear.x) or geometry_msgs/TwistStamped (twist.linear.x)",
        choices=SPEED_TYPES, name="speed.type", read_only=True, default="float64")
    diagnostics_period: float = setting(
        "period of the /diagnostics report (ROS time)", "s", 0.05, 60.0, default=1.0)
    frame_id: str = setting(
        "vehicle frame of the outputs (child_frame_id of ~/state, frame_id of "
        "~/lateral_acceleration)", default="base_link")

    def __post_init__(self) -> None:
        """Validate every field; ``ValueError`` names the parameter and its range."""
        check_settings(self)


#: LoadEstimationConfig fields fixed at start-up (declared ``read_only``); the others are read
#: from the configuration at every step, so the node applies them at run time.
LOAD_ESTIMATION_READ_ONLY: frozenset[str] = frozenset(
    f.name for f in fields(LoadEstimationConfig) if declaration(f).read_only)


@dataclass(frozen=True)
class ParamSpec(Setting):
    """One ROS parameter of the node: a :class:`~roll_predictor.ranges.Setting` with its name.

    Attributes:
        type: one of :data:`TYPES`.
        default: default value (of that type; a tuple for ``double_array``).
        group: which configuration it feeds, one of :data:`GROUPS`.
    """

    type: str = "string"
    default: Any = None
    group: str = "node"

    @property
    def runtime(self) -> bool:
        """Whether a change at run time takes effect without a restart."""
        return not self.read_only

    def range_text(self) -> str:
        """Human-readable allowed values: ``[0.1, 60] s``, ``(0, 1e+06]`` or ``a | b``."""
        if self.choices:
            return " | ".join(self.choices)
        if self.low is None and self.high is None:
            return ""
        left = "(" if self.low_exclusive else "["
        low = "-inf" if self.low is None else f"{self.low:g}"
        high = "inf" if self.high is None else f"{self.high:g}"
        return f"{left}{low}, {high}]" + (f" {self.unit}" if self.unit else "")

    def check(self, value: Any) -> Any:
        """Return ``value`` coerced to this parameter's type; ``ValueError`` naming the range."""
        coerced = _coerce(self, value)
        self.validate(self.name, self.type, coerced)
        return coerced


def _coerce(spec: ParamSpec, value: Any) -> Any:
    kind = spec.type
    if kind == "bool":
        if isinstance(value, bool):
            return value
    elif kind == "integer":
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
    elif kind == "double":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif kind == "string":
        if isinstance(value, str):
            return value
    elif kind == "double_array":
        if isinstance(value, (list, tuple)) and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return tuple(float(v) for v in value)
    raise ValueError(f"{spec.name} must be of type {kind}, got {value!r}")


def _param_spec(name: str, declared: Any, kind: str, value: Any, group: str) -> ParamSpec:
    cast = {"integer": int, "bool": bool, "string": lambda v: getattr(v, "value", v),
            "double_array": lambda v: tuple(float(x) for x in v)}.get(kind, float)
    bound = int if kind == "integer" else float
    low, high = (None if b is None else bound(b) for b in (declared.low, declared.high))
    return ParamSpec(**{**asdict(declared), "low": low, "high": high, "name": name,
                        "type": kind, "default": cast(value), "group": group})


def _walk(config: Any, group: str, depth: int = 0) -> Iterator[tuple[int, ParamSpec]]:
    """``(depth, spec)`` of every ROS setting of ``config`` and its nested configurations."""
    for sub in nested(config):
        yield from _walk(sub, group, depth + 1)
    for name, declared, kind, value, _ in settings(config):
        if declared.ros:
            yield depth, _param_spec(name, declared, kind, value, group)


def _section(name: str) -> str:
    return name.split(".")[0]


def parameter_table(preset_name: str = DEFAULT_PRESET) -> dict[str, ParamSpec]:
    """Every node parameter, in table order; ``vehicle.*`` defaults from the preset."""
    preset = ParamSpec("vehicle preset whose values are the defaults of vehicle.*",
                       choices=tuple(PRESETS), name="vehicle_preset", read_only=True,
                       type="string", default=preset_name, group="vehicle")
    sources = {"node": NodeConfig(), **Configs(vehicle_preset(preset_name)).by_group()}
    walked = [(0, preset)] + [item for group in _SOURCE_ORDER
                              for item in _walk(sources[group], group)]
    sections = list(dict.fromkeys([*SECTIONS, *(_section(spec.name) for _, spec in walked)]))

    def rank(item: tuple[int, ParamSpec]) -> tuple[int, int, int]:
        depth, spec = item
        return (sections.index(_section(spec.name)), -depth, _SOURCE_ORDER.index(spec.group))

    return {spec.name: spec for _, spec in sorted(walked, key=rank)}  # stable: field order


def defaults(preset_name: str = DEFAULT_PRESET) -> dict[str, Any]:
    """Flat ``{name: default}`` of :func:`parameter_table`."""
    return {name: spec.default for name, spec in parameter_table(preset_name).items()}


# --------------------------------------------------------------------------- conversion
def checked_parameters(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Defaults completed by ``flat``, each value checked against the table.

    Unknown names outside the table (``use_sim_time``, other nodes' parameters) are ignored.
    ``ValueError`` names the offending parameter and its allowed range.
    """
    preset_name = flat.get("vehicle_preset", DEFAULT_PRESET)
    if not isinstance(preset_name, str) or preset_name not in PRESETS:
        raise ValueError(f"vehicle_preset = {preset_name!r} must be one of {list(PRESETS)}")
    table = parameter_table(preset_name)
    values = {name: spec.default for name, spec in table.items()}
    for name, value in flat.items():
        if name in table:
            values[name] = table[name].check(value)
    return values


#: Parameters the node no longer has, with what to do instead (named at start-up as unknown).
RETIRED: dict[str, str] = {
    f"load_estimation.{name}": "removed: the roll-gradient learner is the only one; delete it"
    for name in ("model", "method", "empty_preset", "full_preset", "equation_noise_std",
                 "random_walk", "initial_std")}


def unknown_parameters(flat: Iterable[str]) -> list[str]:
    """Names (keys of ``flat``) meant for this node that are not in the table (likely typos).

    That is a name under one of its prefixes (``vehicle.masss``) or one close to one of its
    names (``vehicle_presett``, see :func:`closest_parameter`); other names (``use_sim_time``,
    other nodes' parameters in a shared ``/**`` file) are not this node's concern.
    """
    table = parameter_table()
    prefixes = {name.split(".")[0] for name in table if "." in name}
    return sorted(k for k in flat if k not in table
                  and (k.split(".")[0] in prefixes or closest_parameter(k) is not None))


def closest_parameter(name: str) -> str | None:
    """Return the parameter closest in spelling to ``name``, None if none is close."""
    matches = difflib.get_close_matches(name, list(parameter_table()), n=1, cutoff=0.8)
    return matches[0] if matches else None


def unknown_parameters_text(names: Iterable[str]) -> str:
    """``"vehicle.masss (did you mean vehicle.mass?), filter.foo"``: names with suggestions.

    A retired parameter (:data:`RETIRED`) is named with what to do instead.
    """
    out = []
    for name in names:
        match = closest_parameter(name)
        if name in RETIRED:
            out.append(f"{name} ({RETIRED[name]})")
        else:
            out.append(f"{name} (did you mean {match}?)" if match else name)
    return ", ".join(out)


def _configured(base: Any, values: Mapping[str, Any]) -> Any:
    """Return ``base`` with each ROS setting (nested ones included) taken from ``values``."""
    changes = {}
    for f in fields(base):
        declared = declaration(f)
        if declared is None:
            changes[f.name] = _configured(getattr(base, f.name), values)
        elif declared.ros:
            changes[f.name] = values[parameter_name(type(base), f)]
    return replace(base, **changes)


def configs_from_parameters(flat: Mapping[str, Any]) -> Configs:
    """Return the core configurations of flat (dotted) parameters; missing ones: defaults.

    ``Configs.pipeline()`` is the core the node runs with the parameters ``flat``. Raises
    ``ValueError`` naming the parameter and its allowed range (or the violated cross-field rule)
    when a value or a combination is invalid.
    """
    p = checked_parameters(flat)
    configs = _configured(Configs(vehicle_preset(p["vehicle_preset"])), p)
    check_min_speeds(configs.estimator, configs.prediction)
    return configs


def flatten(nested: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"vehicle": {"mass": 1.0}}`` → ``{"vehicle.mass": 1.0}`` (lists stay values)."""
    out: dict[str, Any] = {}
    for key, value in nested.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def flat_parameters_from_yaml(paths: Iterable[str | Path]) -> dict[str, Any]:
    """Flat parameters from ROS params YAML files, later files overriding earlier ones.

    Every ``ros__parameters`` section of each file is used (any node key, ``/**`` included),
    as :func:`roll_predictor.vehicle.ros_parameters` merges them.
    """
    flat: dict[str, Any] = {}
    for path in paths:
        with open(path, encoding="utf-8") as fh:
            document = yaml.safe_load(fh)
        if document is None:
            continue
        if not isinstance(document, Mapping):
            raise ValueError(f"{path}: not a ROS params YAML (expected '/**: ros__parameters:')")
        flat.update(flatten(vehicle_ros_parameters(document)))
    return flat


def changed_groups(old: Mapping[str, Any], new: Mapping[str, Any]) -> set[str]:
    """Return the groups (see :data:`GROUPS`) with a parameter whose value differs."""
    table = parameter_table(str(new.get("vehicle_preset", DEFAULT_PRESET)))
    return {spec.group for name, spec in table.items() if old.get(name) != new.get(name)}


# --------------------------------------------------------------------------- documents
def _yaml_scalar(value: Any) -> str:
    """YAML text of one value; floats always with a dot or exponent (``1.0``, ``1.0e-06``)."""
    if isinstance(value, tuple):
        value = list(value)
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    return text.removesuffix("...").strip()


YAML_HEADER = (
    "# Parameters of the roll_predictor node, every one at its default. Generated:\n"
    "#   python -m roll_predictor.params yaml > config/roll_predictor.yaml\n"
    "# (test/test_params.py checks it is current). Floats are written as floats: ROS 2 rejects\n"
    "# an integer for a double parameter.\n")


def defaults_yaml(preset_name: str = DEFAULT_PRESET, node: str = "/**") -> str:
    """ROS params YAML with every parameter at its default, one comment line each.

    The ``vehicle.*`` entries are written commented out: their defaults come from
    ``vehicle_preset``, and an explicit value would override any preset chosen later.
    """
    lines = [YAML_HEADER.rstrip("\n"), f"{node}:", "  ros__parameters:"]
    group, seen = None, set()
    for name, spec in parameter_table(preset_name).items():
        head, _, leaf = name.rpartition(".")
        off = "# " if head == "vehicle" else ""
        indent = "    "
        if head != group:
            if head and head in seen:
                raise AssertionError(f"parameter group {head!r} is not contiguous")
            group = head
            seen.add(head)
            if off:
                lines.append(f"{indent}# The preset's values; uncomment a line to override it.")
            if head:
                lines.append(f"{indent}{off}{head}:")
        if head:
            indent += "  "
        allowed = spec.range_text()
        comment = spec.description + (f"; {allowed}" if allowed else "")
        if spec.unit and spec.unit not in allowed:
            comment += f" [{spec.unit}]"
        if spec.read_only:
            comment += " (read-only)"
        lines.append(f"{indent}# {comment}")
        lines.append(f"{indent}{off}{leaf}: {_yaml_scalar(spec.default)}")
    return "\n".join(lines) + "\n"


def markdown_table(preset_name: str = DEFAULT_PRESET) -> str:
    """Return the README's parameter table (name, type, default, range, unit, description)."""
    rows = ["| name | type | default | range | unit | description | read-only | run time |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for spec in parameter_table(preset_name).values():
        allowed = spec.range_text()
        if spec.unit and allowed.endswith(" " + spec.unit):
            allowed = allowed[: -len(spec.unit) - 1]
        default = _yaml_scalar(spec.default)
        rows.append(f"| `{spec.name}` | {spec.type} | `{default}` | {allowed.replace('|', '/')} "
                    f"| {spec.unit} | {spec.description.replace('|', '/')} | "
                    f"{'yes' if spec.read_only else 'no'} | {'yes' if spec.runtime else 'no'} |")
    return "\n".join(rows) + "\n"


if __name__ == "__main__":  # python -m roll_predictor.params [yaml|markdown] [preset]
    import sys

    _kind = sys.argv[1] if len(sys.argv) > 1 else "markdown"
    _preset = sys.argv[2] if len(sys.argv) > 2 else DEFAULT_PRESET
    print(defaults_yaml(_preset) if _kind == "yaml" else markdown_table(_preset), end="")
