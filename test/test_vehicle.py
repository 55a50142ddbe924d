"""Vehicle parameters: Table 1 presets, ROS params YAML round trip, overrides, validation."""

import math
import re

import pytest

from roll_predictor.model.vehicle import (
    FIELD_NAMES,
    GRAVITY,
    PRESETS,
    VehicleParams,
    load_yaml,
    to_yaml,
)

#: Table 1 of Takano et al. (2003), (unloaded, loaded).
TABLE_1 = {
    'mass': (4665.0, 7660.0),
    'yaw_inertia': (13500.0, 24000.0),
    'roll_inertia': (5000.0, 15000.0),
    'roll_moment_arm': (0.4813, 0.9499),
    'cg_to_front_axle': (1.716, 2.056),
    'cg_to_rear_axle': (2.014, 1.674),
    'front_cornering_stiffness': (22750.0, 32750.0),
    'rear_cornering_stiffness': (34500.0, 46000.0),
    'roll_stiffness': (300000.0, 300000.0),
    'roll_damping': (22800.0, 22800.0),
}


def _write(tmp_path, text):
    path = tmp_path / 'params.yaml'
    path.write_text(text, encoding='utf-8')
    return path


@pytest.mark.parametrize('index, name', [(0, 'paper_unloaded'), (1, 'paper_loaded')])
def test_presets_match_table_1(index, name):
    p = PRESETS[name]
    for field, values in TABLE_1.items():
        assert getattr(p, field) == values[index], field
    assert p.sprung_mass == p.mass  # MODEL.md assumption m_s = m
    assert p.roll_yaw_product_of_inertia == 0.0
    assert (p.front_roll_steer, p.rear_roll_steer) == (-0.1, 0.1)  # roll understeer 0.1
    assert GRAVITY == 9.81


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_yaml_round_trip(tmp_path, name):
    original = PRESETS[name].with_values(roll_yaw_product_of_inertia=123.5, track_width=2.1)
    assert load_yaml(_write(tmp_path, to_yaml(original))) == original


def test_explicit_values_override_the_preset(tmp_path):
    path = _write(tmp_path, """
/**:
  ros__parameters:
    vehicle_preset: paper_unloaded
    vehicle:
      roll_moment_arm: 0.6
      mass: 5000
""")
    p = load_yaml(path)
    assert p.roll_moment_arm == 0.6 and p.mass == 5000.0
    assert p.yaw_inertia == PRESETS['paper_unloaded'].yaw_inertia  # rest from the preset


def test_dotted_keys(tmp_path):
    path = _write(tmp_path, """
/**:
  ros__parameters:
    vehicle.roll_damping: 30000.0
    vehicle:
      roll_stiffness: 310000.0
""")
    p = load_yaml(path)
    assert p.roll_damping == 30000.0 and p.roll_stiffness == 310000.0
    assert p.mass == PRESETS['paper_loaded'].mass  # default preset


def test_unknown_preset_in_yaml(tmp_path):
    path = _write(tmp_path, '/**:\n  ros__parameters:\n    vehicle_preset: bus\n')
    with pytest.raises(ValueError, match="'bus' is unknown"):
        load_yaml(path)


BASE = PRESETS['paper_loaded']


@pytest.mark.parametrize('field', [
    'mass', 'sprung_mass', 'yaw_inertia', 'roll_inertia', 'front_cornering_stiffness',
    'rear_cornering_stiffness', 'roll_stiffness', 'roll_damping', 'roll_moment_arm',
    'cg_to_front_axle', 'cg_to_rear_axle', 'track_width'])
@pytest.mark.parametrize('value', [0.0, -1.0])
def test_non_positive_values_are_rejected_naming_field_and_range(field, value):
    with pytest.raises(ValueError, match=rf'vehicle\.{field} = {value} is outside its allowed '
                                         r'range \[[0-9.e+]+, [0-9.e+]+\]'):
        BASE.with_values(**{field: value})


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf])
def test_nan_and_inf_are_rejected(value):
    with pytest.raises(ValueError,
                       match=r'vehicle\.roll_moment_arm = .* allowed range \[0.01, 5.0\]'):
        BASE.with_values(roll_moment_arm=value)


def test_nan_from_yaml_is_rejected(tmp_path):
    path = _write(tmp_path, '/**:\n  ros__parameters:\n    vehicle:\n      mass: .nan\n')
    with pytest.raises(ValueError, match=r'vehicle\.mass = nan'):
        load_yaml(path)


def test_sprung_mass_above_mass():
    with pytest.raises(ValueError, match=r'vehicle\.sprung_mass = 8000.0 kg exceeds vehicle\.mass'
                                         r'.*\(0, mass\]'):
        BASE.with_values(sprung_mass=8000.0)


@pytest.mark.parametrize('factor', [1.0, 0.5])
def test_roll_stiffness_must_exceed_ms_g_hs(factor):
    critical = BASE.sprung_mass * GRAVITY * BASE.roll_moment_arm
    with pytest.raises(ValueError, match=r'vehicle\.roll_stiffness = .* must exceed '
                                         r'sprung_mass\*g\*roll_moment_arm = ' +
                                         re.escape(f'{critical:.1f}')):
        BASE.with_values(roll_stiffness=factor * critical)
    BASE.with_values(roll_stiffness=1.01 * critical)  # just above: valid


def test_unknown_keys_are_rejected(tmp_path):
    path = _write(tmp_path, '/**:\n  ros__parameters:\n    vehicle:\n      massa: 1.0\n')
    with pytest.raises(ValueError, match=r"unknown vehicle parameter\(s\) \['massa'\]"):
        load_yaml(path)


def test_non_numbers_are_rejected(tmp_path):
    path = _write(tmp_path, '/**:\n  ros__parameters:\n    vehicle:\n      mass: heavy\n')
    with pytest.raises(ValueError, match=r'vehicle\.mass must be a number'):
        load_yaml(path)


def test_every_field_has_a_unit_and_range():
    assert len(FIELD_NAMES) == len(VehicleParams.__dataclass_fields__) == 16
