"""The node's parameter table and the flat-parameter → core-configuration conversion (no rclpy).

One table, :func:`parameter_table`, describes every ROS parameter of the ``roll_predictor`` node:
name, type, default, allowed range or choices, unit, description, whether it is read-only
(structural: fixed at start-up) and so whether it can change at run time. Defaults, ranges and
descriptions are taken from the core dataclasses wherever they carry them:

========================  ===============================================================
``vehicle.*``             :data:`roll_predictor.vehicle.FIELD_SPECS`; defaults from the preset
``filter.*`` (noise)      :class:`~roll_predictor.estimator.FilterNoise` (defaults, ``max``)
``filter.*`` (gating)     :class:`~roll_predictor.estimator.EstimatorConfig` (defaults, docs)
``prediction.*``          :class:`~roll_predictor.prediction.PredictionConfig` (``_RANGES``)
``warning.*``             :class:`~roll_predictor.warning.WarningConfig` (``warning._RANGES``)
``steering.*``, ...       :class:`~roll_predictor.pipeline.InputConfig` (defaults, docs)
``plausibility.*``        :class:`~roll_predictor.plausibility.PlausibilityConfig`
                          (defaults, docs, ``PLAUSIBILITY_RANGES``)
``load_estimation.*``     :class:`~roll_predictor.load_estimation.LoadEstimationConfig`
                          (defaults, docs, ``load_estimation._RANGES``)
========================  ===============================================================

Ranges the dataclasses only enforce inside ``__post_init__`` (EstimatorConfig, InputConfig,
ImuMounting) are repeated here; ``test/test_params.py`` checks that both agree.

The same table serves the node (descriptors, set-time validation), the README and the offline
replay, which configures the identical core from YAML with :func:`flat_parameters_from_yaml` and
:func:`configs_from_parameters` (the five core configurations) and
:func:`load_estimation_from_parameters` (the sixth, :func:`pipeline_configs` gives all six in
:class:`~roll_predictor.pipeline.RollPipeline`'s argument order).
"""

from __future__ import annotations

import inspect
import math
import re
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from . import load_estimation as load_module
from . import warning as warning_module
from .estimator import ESTIMATOR_RANGES, EstimatorConfig, FilterNoise
from .load_estimation import LoadEstimationConfig, make_estimator
from .measurement import LEVER_ARM_RANGE, ImuMounting, Mounting
from .pipeline import INPUT_RANGES, InputConfig, check_min_speeds
from .plausibility import PLAUSIBILITY_RANGES, PlausibilityConfig
from .prediction import PredictionConfig
from .vehicle import DEFAULT_PRESET, FIELD_NAMES, FIELD_SPECS, PRESETS, VehicleParams
from .vehicle import from_overrides as vehicle_from_overrides
from .vehicle import preset as vehicle_preset
from .vehicle import ros_parameters as vehicle_ros_parameters
from .warning import WarningConfig

#: Parameter types (the ROS ``ParameterType`` they map to in ``ros/parameters.py``).
TYPES: tuple[str, ...] = ("bool", "integer", "double", "string", "double_array")

STEERING_TYPES: tuple[str, ...] = ("float64", "joint_state")
SPEED_TYPES: tuple[str, ...] = ("float64", "odometry", "twist_stamped")

#: Groups of parameters and the configuration object each one feeds.
GROUPS: tuple[str, ...] = ("vehicle", "estimator", "prediction", "warning", "inputs",
                           "load_estimation", "node")


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter of the node.

    Attributes:
        name: full parameter name (``vehicle.mass``).
        type: one of :data:`TYPES`.
        default: default value (of that type; a tuple for ``double_array``).
        description: one line.
        unit: SI unit ('' when dimensionless or not a number).
        low: inclusive lower bound (numbers; per element for arrays), None if unbounded.
        high: inclusive upper bound, None if unbounded.
        low_exclusive: the lower bound itself is not allowed (``> low``).
        choices: allowed values of a string parameter (empty: any string).
        read_only: structural; only settable at start-up (launch file, YAML, command line).
        group: which configuration it feeds, one of :data:`GROUPS`.
    """

    name: str
    type: str
    default: Any
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_exclusive: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False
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
        if self.choices and coerced not in self.choices:
            raise ValueError(f"{self.name} = {coerced!r} must be one of {list(self.choices)}")
        values = coerced if self.type == "double_array" else (coerced,)
        if self.type in ("integer", "double", "double_array"):
            for v in values:
                if not self._in_range(v):
                    raise ValueError(f"{self.name} = {_show(coerced)} is outside its allowed "
                                     f"range {self.range_text()}".rstrip())
        return coerced

    def _in_range(self, v: float) -> bool:
        if not math.isfinite(v):
            return False
        if self.low is not None and (v < self.low or (self.low_exclusive and v == self.low)):
            return False
        return self.high is None or v <= self.high


def _show(value: Any) -> str:
    return str(list(value)) if isinstance(value, tuple) else repr(value)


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


# --------------------------------------------------------------------------- docstrings
_ATTR_LINE = re.compile(r"^(\s+)(\w+): (.*)$")


def attribute_docs(cls: type) -> dict[str, str]:
    """One-line descriptions from the ``Attributes:`` section of a class docstring."""
    doc = cls.__doc__ or ""
    lines = doc.splitlines()
    try:
        start = next(i for i, line in enumerate(lines) if line.strip() == "Attributes:")
    except StopIteration:
        return {}
    out: dict[str, str] = {}
    indent, current = None, None
    for line in lines[start + 1:]:
        if not line.strip():
            break
        match = _ATTR_LINE.match(line)
        if match and (indent is None or len(match.group(1)) == indent):
            indent, current = len(match.group(1)), match.group(2)
            out[current] = match.group(3).strip()
        elif current is not None:
            out[current] += " " + line.strip()
    return out


def _clean(text: str) -> str:
    """Strip bracketed units, reST backticks and the final full stop from a description."""
    text = re.sub(r"\s*\[[^]]*\]", "", text).replace("``", "")
    return text.strip().rstrip(".")


def _field_default(cls: type, name: str) -> Any:
    f = next(f for f in fields(cls) if f.name == name)
    if f.default is not MISSING:
        return f.default
    return f.default_factory()  # type: ignore[misc]


# --------------------------------------------------------------------------- groups
#: Descriptions (and fallback units) of the noise model; FilterNoise keeps its units as source
#: comments, read by :func:`field_comments`. A new field without an entry still gets a parameter.
FILTER_NOISE_DOCS: dict[str, tuple[str, str]] = {
    "lateral_force_psd": ("N^2 s", "process noise: PSD of unmodelled lateral force"),
    "disturbance_force_std": ("N", "steady-state std of the lateral tyre-force disturbance "
                              "d_F (Gauss-Markov state)"),
    "disturbance_moment_std": ("N m", "steady-state std of the yaw-moment disturbance d_M "
                               "(Gauss-Markov state)"),
    "disturbance_time_constant": ("s", "correlation time of the tyre-force disturbances"),
    "yaw_moment_psd": ("(N m)^2 s", "process noise: PSD of unmodelled yaw moment"),
    "roll_moment_psd": ("(N m)^2 s", "process noise: PSD of unmodelled roll moment"),
    "steer_psd": ("rad^2 s", "process noise: PSD of the road-wheel angle error"),
    "accel_bias_psd": ("(m/s^2)^2/s", "random-walk PSD of the lateral accelerometer bias "
                       "(slow drift; road bank has its own state)"),
    "yaw_gyro_bias_psd": ("(rad/s)^2/s", "random-walk PSD of the yaw gyro bias"),
    "roll_gyro_bias_psd": ("(rad/s)^2/s", "random-walk PSD of the roll gyro bias"),
    "yaw_rate_std": ("rad/s", "yaw-rate noise std of one sample (when the message has no "
                     "covariance)"),
    "roll_rate_std": ("rad/s", "roll-rate noise std of one sample (when the message has no "
                      "covariance)"),
    "lateral_accel_std": ("m/s^2", "lateral specific-force noise std of one sample (when the "
                          "message has no covariance)"),
    "bank_rate_std": ("rad/s", "steady-state std of the road-bank rate (Gauss-Markov state)"),
    "bank_rate_time_constant": ("s", "correlation time of the road-bank rate (how long a bank "
                                "transition lasts)"),
    "bank_time_constant": ("s", "time over which an estimated road bank relaxes to a level road "
                           "without evidence"),
}

#: InputConfig fields exposed as parameters: field -> (parameter name, unit, low, high).
INPUT_PARAMETERS: dict[str, tuple[str, str, float, float]] = {
    field: (name, unit, *INPUT_RANGES[field])
    for field, (name, unit) in {"steering_ratio": ("steering.ratio", ""),
                                "steering_offset": ("steering.offset", ""),
                                "input_timeout": ("input_timeout", "s"),
                                "max_gap": ("max_gap", "s"),
                                "backward_jump": ("backward_jump", "s"),
                                "filter_rate": ("filter.rate", "Hz")}.items()}


def _vehicle_specs(preset_name: str) -> list[ParamSpec]:
    base = vehicle_preset(preset_name)
    out = [ParamSpec("vehicle_preset", "string", preset_name,
                     "vehicle preset whose values are the defaults of vehicle.*",
                     choices=tuple(PRESETS), read_only=True, group="vehicle")]
    for name in FIELD_NAMES:
        spec = FIELD_SPECS[name]
        out.append(ParamSpec(f"vehicle.{name}", "double", float(getattr(base, name)),
                             spec["description"], spec["unit"], float(spec["min"]),
                             float(spec["max"]), group="vehicle"))
    return out


def _imu_specs() -> list[ParamSpec]:
    mounting = ImuMounting()
    docs = attribute_docs(InputConfig)
    return [
        ParamSpec("imu.mounting", "string", Mounting(mounting.kind).value,
                  "IMU mounting model: body (on the sprung mass, raw specific force), chassis "
                  "(does not roll), gravity_compensated", choices=tuple(m.value for m in Mounting),
                  read_only=True, group="estimator"),
        ParamSpec("imu.lever_arm", "double", float(mounting.lever_arm),
                  "height of the IMU above the roll axis (sprung mountings)", "m",
                  *LEVER_ARM_RANGE, group="estimator"),
        ParamSpec("imu.rotation", "double_array",
                  tuple(float(a) for a in _field_default(InputConfig, "imu_rotation")),
                  _clean(docs.get("imu_rotation", "IMU orientation in the vehicle frame")), "rad",
                  -math.pi, math.pi, group="inputs"),
        ParamSpec("imu.use_roll_rate", "bool", bool(_field_default(EstimatorConfig,
                                                                   "use_roll_rate")),
                  "update with the roll-rate gyro (angular_velocity.x); false for chassis",
                  read_only=True, group="estimator"),
    ]


def field_comments(cls: type) -> dict[str, str]:
    """Trailing ``# comment`` of each field line in a class's source (units of FilterNoise)."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    return {m.group(1): m.group(2).strip()
            for m in re.finditer(r"^\s+(\w+): [^#\n]*#\s*([^\n]+)$", source, flags=re.M)}


def _ascii_unit(unit: str) -> str:
    return unit.replace("²", "^2").replace("³", "^3")


def _filter_specs() -> list[ParamSpec]:
    out = []
    comments = field_comments(FilterNoise)
    for f in fields(FilterNoise):
        doc_unit, text = FILTER_NOISE_DOCS.get(f.name, ("", f"filter noise {f.name}"))
        unit = f.metadata.get("unit") or _ascii_unit(comments.get(f.name, doc_unit))
        text = f.metadata.get("description", text)
        out.append(ParamSpec(f"filter.{f.name}", "double", float(f.default), text, unit, 0.0,
                             float(f.metadata["max"]), low_exclusive=True, group="estimator"))
    docs = attribute_docs(EstimatorConfig)
    for name, (low, high, unit) in ESTIMATOR_RANGES.items():
        default = _field_default(EstimatorConfig, name)
        kind = "integer" if isinstance(default, int) else "double"
        cast = int if kind == "integer" else float
        text = _clean(docs[name])
        out.append(ParamSpec(f"filter.{name}", kind, cast(default), text, unit, cast(low),
                             cast(high), group="estimator"))
    out.append(_input_spec("filter_rate"))
    return out


def _input_spec(field_name: str) -> ParamSpec:
    """Return the parameter of InputConfig field ``field_name`` (:data:`INPUT_PARAMETERS`)."""
    name, unit, low, high = INPUT_PARAMETERS[field_name]
    text = _clean(attribute_docs(InputConfig)[field_name])
    return ParamSpec(name, "double", float(_field_default(InputConfig, field_name)), text, unit,
                     low, high, group="inputs")


def _prediction_specs() -> list[ParamSpec]:
    docs = attribute_docs(PredictionConfig)
    ranges = PredictionConfig._RANGES
    out = []
    for f in fields(PredictionConfig):
        spec, text = ranges[f.name], _clean(docs.get(f.name, f.name))
        if "options" in spec:
            out.append(ParamSpec(f"prediction.{f.name}", "string", f.default, text,
                                 choices=tuple(spec["options"]), group="prediction"))
        else:
            out.append(ParamSpec(f"prediction.{f.name}", "double", float(f.default), text,
                                 spec["unit"], float(spec["low"]), float(spec["high"]),
                                 group="prediction"))
    return out


def _warning_specs() -> list[ParamSpec]:
    docs = attribute_docs(WarningConfig)
    ranges = warning_module._RANGES
    out = []
    for f in fields(WarningConfig):
        low, high, unit = ranges[f.name]
        text = _clean(docs.get(f.name, f.name))
        out.append(ParamSpec(f"warning.{f.name}", "double", float(f.default), text, unit,
                             float(low), float(high), group="warning"))
    return out


def _input_specs() -> list[ParamSpec]:
    derived = {INPUT_PARAMETERS[f][0]: _input_spec(f) for f in INPUT_PARAMETERS}
    return [
        ParamSpec("steering.type", "string", "float64",
                  "message type on vehicle/steering_angle: std_msgs/Float64 or "
                  "sensor_msgs/JointState", choices=STEERING_TYPES, read_only=True,
                  group="node"),
        ParamSpec("steering.joint_name", "string", "steering",
                  "JointState joint whose position is the steering angle (steering.type "
                  "joint_state)", group="node"),
        derived["steering.ratio"],
        derived["steering.offset"],
        ParamSpec("speed.type", "string", "float64",
                  "message type on vehicle/speed: std_msgs/Float64, nav_msgs/Odometry "
                  "(twist.twist.linear.x) or geometry_msgs/TwistStamped (twist.linear.x)",
                  choices=SPEED_TYPES, read_only=True, group="node"),
        derived["input_timeout"],
        derived["max_gap"],
        derived["backward_jump"],
    ]


def _plausibility_specs() -> list[ParamSpec]:
    docs = attribute_docs(PlausibilityConfig)
    return [ParamSpec(f"plausibility.{f.name}", "double", float(f.default), _clean(docs[f.name]),
                      PLAUSIBILITY_RANGES[f.name][2], *PLAUSIBILITY_RANGES[f.name][:2],
                      group="inputs")
            for f in fields(PlausibilityConfig)]


#: LoadEstimationConfig fields fixed at start-up: the method and load model, and what the
#: estimator builds once (band-pass, excitation filter, bounds, prior, replay window). The
#: others are read from the configuration at every step, so the node applies them at run time.
LOAD_ESTIMATION_READ_ONLY: frozenset[str] = frozenset({
    "enabled", "method", "empty_preset", "full_preset", "band_low", "band_high",
    "excitation_window", "max_rebuild_time", "min_roll_moment_arm", "max_roll_moment_arm",
    "initial_std"})


def _load_estimation_specs() -> list[ParamSpec]:
    docs = attribute_docs(LoadEstimationConfig)
    docs["method"] = ("estimator of the roll moment: rls (recursive least squares with "
                      "forgetting) or ekf (output-error extended Kalman filter); see "
                      "docs/load_estimation.md")
    choices = {"method": load_module.METHODS, "empty_preset": tuple(PRESETS),
               "full_preset": tuple(PRESETS)}
    out = []
    for f in fields(LoadEstimationConfig):
        common = {"read_only": f.name in LOAD_ESTIMATION_READ_ONLY, "group": "load_estimation"}
        name, text = f"load_estimation.{f.name}", _clean(docs.get(f.name, f.name))
        if isinstance(f.default, bool):
            out.append(ParamSpec(name, "bool", f.default, text, **common))
        elif isinstance(f.default, str):
            out.append(ParamSpec(name, "string", f.default, text, choices=choices[f.name],
                                 **common))
        else:
            low, high, unit = load_module._RANGES[f.name]
            kind = "integer" if isinstance(f.default, int) else "double"
            cast = int if kind == "integer" else float
            out.append(ParamSpec(name, kind, cast(f.default), text, unit, cast(low),
                                 cast(high), **common))
    return out


def _node_specs() -> list[ParamSpec]:
    return [
        ParamSpec("diagnostics_period", "double", 1.0,
                  "period of the /diagnostics report (ROS time)", "s", 0.05, 60.0),
        ParamSpec("frame_id", "string", "base_link",
                  "vehicle frame of the outputs (child_frame_id of ~/state, frame_id of "
                  "~/lateral_acceleration)"),
    ]


def parameter_table(preset_name: str = DEFAULT_PRESET) -> dict[str, ParamSpec]:
    """Every node parameter, in declaration order; ``vehicle.*`` defaults from the preset."""
    specs: Iterable[ParamSpec] = [
        *_vehicle_specs(preset_name), *_imu_specs(), *_filter_specs(), *_prediction_specs(),
        *_warning_specs(), *_input_specs(), *_plausibility_specs(), *_load_estimation_specs(),
        *_node_specs()]
    return {s.name: s for s in specs}


def defaults(preset_name: str = DEFAULT_PRESET) -> dict[str, Any]:
    """Flat ``{name: default}`` of :func:`parameter_table`."""
    return {name: spec.default for name, spec in parameter_table(preset_name).items()}


# --------------------------------------------------------------------------- conversion
def _prefixed(flat: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    n = len(prefix) + 1
    return {k[n:]: v for k, v in flat.items() if k.startswith(prefix + ".")}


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


def unknown_parameters(flat: Mapping[str, Any]) -> list[str]:
    """Names under this node's prefixes that are not in the table (likely typos)."""
    table = parameter_table()
    prefixes = {name.split(".")[0] for name in table if "." in name}
    return sorted(k for k in flat if k not in table and k.split(".")[0] in prefixes)


def configs_from_parameters(flat: Mapping[str, Any]
                            ) -> tuple[VehicleParams, EstimatorConfig, PredictionConfig,
                                       WarningConfig, InputConfig]:
    """Core configurations from flat (dotted) parameters; missing ones take their defaults.

    Raises ``ValueError`` naming the parameter and its allowed range (or the violated
    cross-field rule) when a value or a combination is invalid, ``load_estimation.*``
    included (its configuration: :func:`load_estimation_from_parameters`).
    """
    return pipeline_configs(flat)[:5]


def load_estimation_from_parameters(flat: Mapping[str, Any]) -> LoadEstimationConfig:
    """Return the :class:`LoadEstimationConfig` of flat parameters (``load_estimation.*``).

    Checks everything :func:`configs_from_parameters` checks (``ValueError`` likewise).
    """
    return pipeline_configs(flat)[5]


def pipeline_configs(flat: Mapping[str, Any]) -> tuple[VehicleParams, EstimatorConfig,
                                                       PredictionConfig, WarningConfig,
                                                       InputConfig, LoadEstimationConfig]:
    """All six configurations of :class:`~roll_predictor.pipeline.RollPipeline`, in order.

    :func:`configs_from_parameters` plus the load estimation: ``RollPipeline(*pipeline_configs(
    flat))`` is the core the node runs with the parameters ``flat``.
    """
    p = checked_parameters(flat)
    load = LoadEstimationConfig.from_mapping(_prefixed(p, "load_estimation"))
    if load.enabled and (p["imu.mounting"] == Mounting.CHASSIS.value
                         or not p["imu.use_roll_rate"]):
        raise ValueError(
            f"load_estimation.enabled = true needs the roll-rate gyro on the sprung mass, "
            f"not imu.mounting = {p['imu.mounting']!r} with imu.use_roll_rate = "
            f"{str(p['imu.use_roll_rate']).lower()}: use imu.mounting 'body' or "
            f"'gravity_compensated' with imu.use_roll_rate true, or load_estimation.enabled "
            f"false")
    vehicle = vehicle_from_overrides(vehicle_preset(p["vehicle_preset"]),
                                     _prefixed(p, "vehicle"))
    noise = FilterNoise(**{f.name: p[f"filter.{f.name}"] for f in fields(FilterNoise)})
    mounting = ImuMounting(Mounting(p["imu.mounting"]), p["imu.lever_arm"])
    estimator = EstimatorConfig(mounting=mounting, use_roll_rate=p["imu.use_roll_rate"],
                                noise=noise,
                                **{k: p[f"filter.{k}"] for k in ESTIMATOR_RANGES})
    prediction = PredictionConfig(**{f.name: p[f"prediction.{f.name}"]
                                     for f in fields(PredictionConfig)})
    warning = WarningConfig(**{f.name: p[f"warning.{f.name}"] for f in fields(WarningConfig)})
    check_min_speeds(estimator, prediction)
    plausibility = PlausibilityConfig(**{f.name: p[f"plausibility.{f.name}"]
                                         for f in fields(PlausibilityConfig)})
    inputs = InputConfig(imu_rotation=tuple(p["imu.rotation"]), plausibility=plausibility,
                         **{k: p[name] for k, (name, *_) in INPUT_PARAMETERS.items()})
    if load.enabled:
        make_estimator(load, vehicle, mounting)  # bounds valid on the load model
    return vehicle, estimator, prediction, warning, inputs, load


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
