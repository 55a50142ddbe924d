"""Vehicle parameter set of the 3-DOF yaw-roll model, its presets and its YAML form.

All values are SI (kg, m, kg m², N/rad, N m/rad, N m s/rad, rad/rad). The field names are the
ROS parameter names of the node under the ``vehicle.`` prefix, so a params YAML of the form

    /**:
      ros__parameters:
        vehicle_preset: paper_loaded
        vehicle:
          roll_moment_arm: 0.9

configures the node, replay and the command line alike.

Presets ``paper_unloaded`` and ``paper_loaded`` are Table 1 of Takano et al. (2003). The paper
omits the sprung mass, the track width and the roll-centre height; the presets assume
``sprung_mass = mass`` (as the paper's equations are written with one mass for both), a track
width of 1.8 m and a roll-centre height of 0.7 m above the ground. Roll steer is the roll
understeer of magnitude 0.1 rad/rad on both axles that the paper's Figs. 5-6 use
(``front_roll_steer = -0.1``, ``rear_roll_steer = +0.1``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any, Mapping

import yaml

from ..ranges import Setting, check_settings, declaration, setting

#: Gravitational acceleration [m/s²] (the paper's value).
GRAVITY = 9.81


#: Vehicle parameters ``roll-predictor identify`` fits by default (kept here so that the command
#: line's help does not import the fitting code and scipy.optimize). The roll moment arm is not
#: among them: in ordinary driving the roll response is nearly quasi-static, which fixes the roll
#: gradient ``m_s h_s / (K_phi - m_s g h_s)`` well but ``h_s`` and ``K_phi`` only jointly
#: (correlation about 0.995 on the truth plant); add it to ``fit`` (and fix ``roll_stiffness``).
DEFAULT_FIT: tuple[str, ...] = ("front_cornering_stiffness", "rear_cornering_stiffness",
                                "roll_stiffness", "roll_damping")
#: Every parameter :func:`roll_predictor.identify.identify` can fit (positive fields of the
#: roll/yaw dynamics).
FITTABLE: tuple[str, ...] = DEFAULT_FIT + ("roll_moment_arm", "roll_inertia", "yaw_inertia")


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of the linear 3-DOF (side slip, yaw, roll) model of Takano et al. (2003).

    Cornering stiffnesses are per tyre (two tyres per axle), as in the paper. The roll inertia is
    about the roll axis; the roll moment arm ``h_s`` is the height of the sprung-mass CG above the
    roll axis. Construction validates every field and raises ``ValueError`` naming the field and
    its allowed range.
    """

    PREFIX = "vehicle"

    mass: float = setting("total vehicle mass m", "kg", 100.0, 200000.0)
    sprung_mass: float = setting("sprung mass m_s (<= mass)", "kg", 50.0, 200000.0)
    yaw_inertia: float = setting("yaw moment of inertia I", "kg m^2", 10.0, 5.0e6)
    roll_inertia: float = setting(
        "roll moment of inertia I_phi about the roll axis", "kg m^2", 10.0, 5.0e6)
    roll_yaw_product_of_inertia: float = setting(
        "roll-yaw product of inertia I_xz (the paper uses 0)", "kg m^2", -1.0e6, 1.0e6)
    roll_moment_arm: float = setting(
        "roll moment arm h_s: sprung CG above roll axis", "m", 0.01, 5.0)
    cg_to_front_axle: float = setting("distance CG to front axle l_f", "m", 0.1, 15.0)
    cg_to_rear_axle: float = setting("distance CG to rear axle l_r", "m", 0.1, 15.0)
    front_cornering_stiffness: float = setting(
        "cornering stiffness K_f of one front tyre", "N/rad", 100.0, 2.0e6)
    rear_cornering_stiffness: float = setting(
        "cornering stiffness K_r of one rear tyre", "N/rad", 100.0, 2.0e6)
    roll_stiffness: float = setting("total roll stiffness K_phi", "N m/rad", 100.0, 1.0e8)
    roll_damping: float = setting("total roll damping C_phi", "N m s/rad", 1.0, 1.0e7)
    front_roll_steer: float = setting(
        "front roll steer d(alpha_f)/d(phi); < 0 is roll understeer", "rad/rad", -1.0, 1.0)
    rear_roll_steer: float = setting(
        "rear roll steer d(alpha_r)/d(phi); > 0 is roll understeer", "rad/rad", -1.0, 1.0)
    track_width: float = setting("track width T (for load transfer)", "m", 0.5, 4.0)
    roll_center_height: float = setting(
        "roll-centre height h_R above ground (for load transfer)", "m", 0.0, 3.0)

    def __post_init__(self) -> None:
        """Validate every field; raise ``ValueError`` naming the field and its range."""
        check_settings(self)
        if self.sprung_mass > self.mass:
            raise ValueError(f"vehicle.sprung_mass = {self.sprung_mass} kg exceeds vehicle.mass = "
                             f"{self.mass} kg: the allowed range is (0, mass]")
        critical = self.sprung_mass * GRAVITY * self.roll_moment_arm
        if self.roll_stiffness <= critical:
            raise ValueError(
                f"vehicle.roll_stiffness = {self.roll_stiffness} N m/rad must exceed "
                f"sprung_mass*g*roll_moment_arm = {critical:.1f} N m/rad (else the body is "
                "statically unstable in roll)")
        # The mass matrix must be positive definite: I*I_phi > I_xz^2 and m*I_phi > (m_s h_s)^2.
        if self.roll_yaw_product_of_inertia ** 2 >= self.yaw_inertia * self.roll_inertia:
            raise ValueError("vehicle.roll_yaw_product_of_inertia must satisfy I_xz^2 < "
                             "yaw_inertia*roll_inertia (positive definite inertia)")
        if (self.sprung_mass * self.roll_moment_arm) ** 2 >= self.mass * self.roll_inertia:
            raise ValueError("vehicle.roll_inertia must exceed "
                             "(sprung_mass*roll_moment_arm)^2/mass (positive definite "
                             "mass matrix)")

    @property
    def wheelbase(self) -> float:
        """Wheelbase l_f + l_r [m]."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    def to_dict(self) -> dict[str, float]:
        """Plain ``{field: value}`` mapping, floats only."""
        return {k: float(v) for k, v in asdict(self).items()}

    def with_values(self, **changes: float) -> "VehicleParams":
        """Copy with some fields changed (validated again)."""
        return replace(self, **changes)


#: Field names in declaration order (the node's ``vehicle.*`` parameter names).
FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in fields(VehicleParams))

#: Declaration (unit, range, description) per field.
FIELD_SPECS: dict[str, Setting] = {f.name: declaration(f) for f in fields(VehicleParams)}

_ASSUMED = dict(track_width=1.8, roll_center_height=0.7, roll_yaw_product_of_inertia=0.0,
                front_roll_steer=-0.1, rear_roll_steer=0.1)

PRESETS: dict[str, VehicleParams] = {
    "paper_unloaded": VehicleParams(
        mass=4665.0, sprung_mass=4665.0, yaw_inertia=13500.0, roll_inertia=5000.0,
        roll_moment_arm=0.4813, cg_to_front_axle=1.716, cg_to_rear_axle=2.014,
        front_cornering_stiffness=22750.0, rear_cornering_stiffness=34500.0,
        roll_stiffness=300000.0, roll_damping=22800.0, **_ASSUMED),
    "paper_loaded": VehicleParams(
        mass=7660.0, sprung_mass=7660.0, yaw_inertia=24000.0, roll_inertia=15000.0,
        roll_moment_arm=0.9499, cg_to_front_axle=2.056, cg_to_rear_axle=1.674,
        front_cornering_stiffness=32750.0, rear_cornering_stiffness=46000.0,
        roll_stiffness=300000.0, roll_damping=22800.0, **_ASSUMED),
}

DEFAULT_PRESET = "paper_loaded"


def preset(name: str) -> VehicleParams:
    """Return the named preset; ``ValueError`` listing the known names otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"vehicle_preset = {name!r} is unknown; choose one of "
                         f"{sorted(PRESETS)}") from None


def from_overrides(base: VehicleParams, overrides: Mapping[str, Any]) -> VehicleParams:
    """Apply ``{field: value}`` overrides to ``base``; unknown names raise ``ValueError``."""
    if not isinstance(overrides, Mapping):
        raise ValueError(f"vehicle parameters must be a mapping of names to numbers, "
                         f"got {overrides!r}")
    unknown = sorted(set(overrides) - set(FIELD_NAMES))
    if unknown:
        raise ValueError(f"unknown vehicle parameter(s) {unknown}; known: {list(FIELD_NAMES)}")
    values = {}
    for k, v in overrides.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"vehicle.{k} must be a number, got {v!r}")
        values[k] = float(v)
    return replace(base, **values)


def ros_parameters(document: Mapping[str, Any]) -> dict[str, Any]:
    """Merge the ``ros__parameters`` sections of a ROS params YAML document (any node key).

    Nested dictionaries are kept nested (``{"vehicle": {"mass": ...}}``); dotted keys
    (``"vehicle.mass"``) are unfolded to the same nesting.
    """
    merged: dict[str, Any] = {}
    found = False
    for section in (document or {}).values():
        if isinstance(section, Mapping) and isinstance(section.get("ros__parameters"), Mapping):
            _merge(merged, _unfold(section["ros__parameters"]))
            found = True
    if not found:
        raise ValueError("not a ROS params YAML: expected '<node or /**>: ros__parameters: {...}'")
    return merged


def _unfold(params: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in params.items():
        value = _unfold(value) if isinstance(value, Mapping) else value
        head, *rest = str(key).split(".")
        for part in reversed(rest):
            value = {part: value}
        _merge(out, {head: value})
    return out


def _merge(into: dict[str, Any], other: Mapping[str, Any]) -> None:
    for key, value in other.items():
        if isinstance(value, Mapping) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = dict(value) if isinstance(value, Mapping) else value


def from_parameters(params: Mapping[str, Any],
                    default_preset: str = DEFAULT_PRESET) -> VehicleParams:
    """Vehicle from merged ROS parameters: ``vehicle_preset`` then explicit ``vehicle.*``."""
    base = preset(str(params.get("vehicle_preset", default_preset)))
    return from_overrides(base, params.get("vehicle", {}) or {})


def load_yaml(path: str | Path, default_preset: str = DEFAULT_PRESET) -> VehicleParams:
    """Read a vehicle from a ROS params YAML file (``/**: ros__parameters: ...``)."""
    with open(path, encoding="utf-8") as fh:
        document = yaml.safe_load(fh)
    if not isinstance(document, Mapping):
        raise ValueError(f"{path}: not a ROS params YAML (expected '/**: ros__parameters:')")
    return from_parameters(ros_parameters(document), default_preset)


def to_yaml(params: VehicleParams, node: str = "/**") -> str:
    """ROS params YAML text with every ``vehicle.*`` value written as a float."""
    return yaml.safe_dump({node: {"ros__parameters": {"vehicle": params.to_dict()}}},
                          sort_keys=False)


def save_yaml(params: VehicleParams, path: str | Path) -> None:
    """Write :func:`to_yaml` to ``path``."""
    Path(path).write_text(to_yaml(params), encoding="utf-8")
