"""ROS parameters of the node from the core table :mod:`roll_predictor.params`.

:func:`descriptor` turns a :class:`~roll_predictor.params.ParamSpec` into a
``ParameterDescriptor`` (description with unit, FloatingPointRange / IntegerRange, choices in
``additional_constraints``, ``read_only``). :class:`ParameterHandler` declares them all,
validates every set request by building the core configurations from the would-be values
(rejecting with a message naming the parameter and its range) and, once rclpy has stored the
accepted values, hands the new configurations to the node (post-set callback).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from .. import params as core
from ..configs import Configs

_TYPES = {
    "bool": ParameterType.PARAMETER_BOOL,
    "integer": ParameterType.PARAMETER_INTEGER,
    "double": ParameterType.PARAMETER_DOUBLE,
    "string": ParameterType.PARAMETER_STRING,
    "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY,
}

#: Called with (configs, changed groups, flat values) after accepted changes.
ApplyCallback = Callable[[Configs, set, dict], None]


def descriptor(spec: core.ParamSpec) -> ParameterDescriptor:
    """``ParameterDescriptor`` of one table entry."""
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    d = ParameterDescriptor(name=spec.name, type=_TYPES[spec.type], description=text,
                            read_only=spec.read_only)
    if spec.choices:
        d.additional_constraints = "one of: " + ", ".join(spec.choices)
    elif spec.type == "double" and spec.low is not None and spec.high is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                     to_value=float(spec.high), step=0.0)]
        if spec.low_exclusive:
            d.additional_constraints = f"> {spec.low:g}"
    elif spec.type == "integer" and spec.low is not None and spec.high is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                        step=1)]
    elif spec.type == "double_array" and spec.low is not None:
        d.additional_constraints = f"each element in {spec.range_text()}"
    return d


def _plain(value: Any) -> Any:
    """Convert an rclpy parameter value to the table's Python type (arrays as tuples)."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    return tuple(value) if isinstance(value, list) else value


class ParameterHandler:
    """Declares the node's parameters and validates and applies changes.

    Args:
        node: the node to declare on.
        apply: called after accepted changes with the new configurations
            (:func:`roll_predictor.params.configs_from_parameters`), the set of changed groups
            and the new flat values.
    """

    def __init__(self, node: Node, apply: ApplyCallback) -> None:
        self._node = node
        self._apply = apply
        preset = node.declare_parameter(
            "vehicle_preset", core.defaults()["vehicle_preset"],
            descriptor(core.parameter_table()["vehicle_preset"])).value
        self.table = core.parameter_table(preset if preset in core.PRESETS
                                          else core.DEFAULT_PRESET)
        self._declare(spec for name, spec in self.table.items() if name != "vehicle_preset")
        self._check_overrides()
        self.values = {name: _plain(node.get_parameter(name).value) for name in self.table}
        self.configs = core.configs_from_parameters(self.values)  # ValueError: bad start-up
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)

    def _declare(self, specs: Iterable[core.ParamSpec]) -> None:
        for spec in specs:
            self._node.declare_parameter(spec.name, _default(spec), descriptor(spec))

    def _check_overrides(self) -> None:
        """Start-up values (params files, ``-p``) for parameters the node does not have.

        rclpy ignores them silently. Names meant for this node
        (:func:`roll_predictor.params.unknown_parameters`: ``vehicle.masss``) raise
        ``ValueError``, as ``roll-predictor replay`` rejects them; the rest (another node's
        parameters in a shared ``/**`` file) are named in a warning.
        """
        # rclpy keeps the overrides that apply to this node only in this attribute.
        overrides = getattr(self._node, "_parameter_overrides", {})
        undeclared = sorted(n for n in overrides if not self._node.has_parameter(n))
        typos = core.unknown_parameters(undeclared)
        if typos:
            raise ValueError(f"unknown parameter(s) {core.unknown_parameters_text(typos)}; "
                             "`ros2 param list` shows the node's parameters")
        if undeclared:
            self._node.get_logger().warning(
                f"ignoring start-up value(s) of parameter(s) this node does not have: "
                f"{', '.join(undeclared)}")

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        """On-set callback: accept only values that give valid configurations."""
        candidate = dict(self.values)
        for p in parameters:
            if p.name not in self.table:
                continue
            if p.type_ == Parameter.Type.NOT_SET:
                return SetParametersResult(successful=False,
                                           reason=f"{p.name} cannot be undeclared")
            candidate[p.name] = _plain(p.value)
        try:
            core.configs_from_parameters(candidate)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _applied(self, parameters: list[Parameter]) -> None:
        """Post-set callback: rebuild the configurations and hand the changes to the node."""
        new = dict(self.values)
        for p in parameters:
            if p.name in self.table:
                new[p.name] = self.table[p.name].check(_plain(p.value))
        groups = core.changed_groups(self.values, new)
        if not groups:
            return
        self.configs = core.configs_from_parameters(new)
        self.values = new
        self._apply(self.configs, groups, new)


def _default(spec: core.ParamSpec) -> Any:
    return list(spec.default) if spec.type == "double_array" else spec.default
