"""One declaration per setting: :func:`setting` in a configuration dataclass's field (no rclpy).

Every configuration dataclass (:class:`~roll_predictor.vehicle.VehicleParams`, ``ImuMounting``,
``FilterNoise``, ``EstimatorConfig``, ``PredictionConfig``, ``WarningConfig``, ``InputConfig``,
``LoadEstimationConfig``, the node's ``NodeConfig``, the plant's ``PlantConfig`` and
``SensorConfig``) declares each field with :func:`setting`: description, SI unit, range or
choices, default. :func:`check_settings` validates an instance from that metadata (messages name
the parameter and its range) and :mod:`roll_predictor.params` builds the ROS parameter table,
the descriptors, ``config/roll_predictor.yaml`` and the README table from it.

How to add a setting (here ``warning.hold_time``)::

    @dataclass(frozen=True)
    class WarningConfig:
        PREFIX = "warning"  # parameter names <PREFIX>.<field>; no annotation: not a field
        hold_time: float = setting("a level drops only after ... this long", "s", 0.0, 60.0,
                                   default=1.0)
        limit: str = setting("which limit counts", choices=("ltr", "roll"), default="ltr")

        def __post_init__(self) -> None:
            check_settings(self)  # then the cross-field rules

The parameter type follows the annotation (``bool``, ``int`` -> integer, ``float`` -> double,
``str`` or an Enum -> string, ``tuple[float, ...]`` -> double_array, each element in range).
Options: ``name=`` a parameter name other than ``<PREFIX>.<field>``, ``ros=False`` validated
but not a ROS parameter, ``read_only=True`` fixed at start-up, ``low_exclusive=True`` for
``(low, high]``, ``optional=True`` accepts None. A field whose default is a configuration
dataclass is nested (its own settings, its own PREFIX). Then regenerate the YAML and the
README table: ``python -m roll_predictor.params yaml > config/roll_predictor.yaml`` and
``python -m roll_predictor.params markdown``.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, Field, dataclass, field, fields, is_dataclass
from typing import Any, Iterator

_KEY = "setting"
_KINDS = {"bool": "bool", "int": "integer", "float": "double", "str": "string"}


@dataclass(frozen=True)
class Setting:
    """Declaration of one configuration field (see the module docstring).

    Attributes:
        description: one line, without the unit.
        unit: SI unit ('' when dimensionless or not a number).
        low: inclusive lower bound (numbers; per element for tuples), None if unbounded.
        high: inclusive upper bound, None if unbounded.
        low_exclusive: the lower bound itself is not allowed.
        choices: allowed values of a string (empty: any string).
        optional: None is allowed.
        name: the parameter name when it is not ``<PREFIX>.<field>``.
        ros: whether it is a ROS parameter of the node.
        read_only: structural; only settable at start-up.
    """

    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_exclusive: bool = False
    choices: tuple[str, ...] = ()
    optional: bool = False
    name: str | None = None
    ros: bool = True
    read_only: bool = False

    def range_text(self) -> str:
        """``[low, high] unit`` as declared (``(`` when the lower bound is excluded)."""
        low = "-inf" if self.low is None else self.low
        high = "inf" if self.high is None else self.high
        left = "(" if self.low_exclusive else "["
        return f"{left}{low}, {high}] {self.unit}".rstrip()

    def in_range(self, value: float) -> bool:
        """Whether the number ``value`` is finite and inside the range."""
        return math.isfinite(value) and not (
            (self.low is not None and (value < self.low
                                       or (self.low_exclusive and value == self.low)))
            or (self.high is not None and value > self.high))

    def validate(self, name: str, kind: str, value: Any, length: int | None = None) -> None:
        """Raise ``ValueError`` naming ``name`` and the range unless ``value`` is allowed."""
        if value is None and self.optional:
            return
        if kind == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{name} must be true or false, got {value!r}")
        elif kind == "string":
            text = getattr(value, "value", value)
            if self.choices and text not in self.choices:
                raise ValueError(f"{name} = {text!r} must be one of {list(self.choices)}")
            if not isinstance(text, str):
                raise ValueError(f"{name} must be a string, got {value!r}")
        elif kind == "double_array":
            self._check_array(name, value, length)
        else:
            self._check_number(name, kind, value)

    def _check_number(self, name: str, kind: str, value: Any) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{name} must be a number in {self.range_text()}, got {value!r}")
        if not self.in_range(value):
            raise ValueError(f"{name} = {value!r} is outside its allowed range "
                             f"{self.range_text()}")
        if kind == "integer" and not float(value).is_integer():
            raise ValueError(f"{name} = {value!r} must be an integer")

    def _check_array(self, name: str, value: Any, length: int | None) -> None:
        ok = (isinstance(value, (tuple, list)) and (length is None or len(value) == length)
              and all(not isinstance(v, bool) and isinstance(v, (int, float))
                      and self.in_range(v) for v in value))
        if not ok:
            count = "" if length is None else f"{length} "
            raise ValueError(f"{name} = {value!r} must be {count}numbers, each in "
                             f"{self.range_text()}")


def setting(description: str, unit: str = "", low: float | None = None,
            high: float | None = None, *, default: Any = MISSING, **options: Any) -> Any:
    """Dataclass field declaring a setting (options: the fields of :class:`Setting`)."""
    return field(default=default,
                 metadata={_KEY: Setting(description, unit, low, high, **options)})


def declaration(f: Field) -> Setting | None:
    """Return the :class:`Setting` of a dataclass field, None for a nested configuration."""
    return f.metadata.get(_KEY)


def kind(f: Field) -> str:
    """Parameter type of a field from its annotation (see the module docstring)."""
    text = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    text = text.removeprefix("Optional[").split("|")[0].strip()
    head = text.split("[")[0].rstrip("]")
    return "double_array" if head in ("tuple", "Tuple") else _KINDS.get(head, "string")


def parameter_name(cls: type, f: Field) -> str:
    """Full name of a field's setting: its ``name`` or ``<PREFIX>.<field>``."""
    declared = declaration(f)
    if declared is not None and declared.name:
        return declared.name
    prefix = getattr(cls, "PREFIX", "")
    return f"{prefix}.{f.name}" if prefix else f.name


def settings(config: Any) -> Iterator[tuple[str, Setting, str, Any, Field]]:
    """``(name, setting, kind, value, field)`` of each declared field of ``config``.

    Nested configurations are not entered (see :func:`nested`); a field that is neither
    declared nor nested raises ``TypeError`` (every field of a configuration is a setting).
    """
    for f in fields(config):
        declared, value = declaration(f), getattr(config, f.name)
        if declared is not None:
            yield parameter_name(type(config), f), declared, kind(f), value, f
        elif not is_dataclass(value):
            raise TypeError(f"{type(config).__name__}.{f.name} is not declared with setting()")


def nested(config: Any) -> Iterator[Any]:
    """Yield the nested configurations (dataclass values of undeclared fields) of ``config``."""
    for f in fields(config):
        value = getattr(config, f.name)
        if declaration(f) is None and is_dataclass(value):
            yield value


def check_settings(config: Any) -> None:
    """Validate every declared field of ``config``; ``ValueError`` names it and its range."""
    for name, declared, field_kind, value, f in settings(config):
        length = len(f.default) if isinstance(f.default, tuple) else None
        declared.validate(name, field_kind, value, length)
