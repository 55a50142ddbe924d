"""The core parameter table against the dataclasses, YAML loading and rejection messages."""

import ast
import math
import re
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from roll_predictor import params
from roll_predictor.estimator import EstimatorConfig, FilterNoise
from roll_predictor.load_estimation import LoadEstimationConfig
from roll_predictor.measurement import ImuMounting
from roll_predictor.pipeline import InputConfig
from roll_predictor.plausibility import PlausibilityConfig
from roll_predictor.prediction import PredictionConfig
from roll_predictor.vehicle import FIELD_NAMES, PRESETS, ros_parameters
from roll_predictor.warning import WarningConfig

REPO = Path(__file__).resolve().parents[1]


def test_every_dataclass_field_has_a_parameter():
    table = params.parameter_table()
    expected = ([f"vehicle.{n}" for n in FIELD_NAMES]
                + [f"filter.{f.name}" for f in fields(FilterNoise)]
                + [f"filter.{n}" for n in ("min_speed", "speed_hysteresis", "gate_threshold",
                                           "max_consecutive_rejections")]
                + [f"prediction.{f.name}" for f in fields(PredictionConfig)]
                + [f"warning.{f.name}" for f in fields(WarningConfig)]
                + [f"load_estimation.{f.name}" for f in fields(LoadEstimationConfig)]
                + ["vehicle_preset", "imu.mounting", "imu.lever_arm", "imu.rotation",
                   "imu.use_roll_rate", "steering.type", "steering.joint_name",
                   "steering.ratio", "steering.offset", "speed.type", "input_timeout",
                   "max_gap", "backward_jump", "filter.rate", "diagnostics_period",
                   "frame_id"]
                + [f"plausibility.{f.name}" for f in fields(PlausibilityConfig)])
    assert sorted(table) == sorted(expected)
    for spec in table.values():
        assert spec.type in params.TYPES and spec.group in params.GROUPS
        assert spec.description and "``" not in spec.description, spec.name
        spec.check(spec.default)  # every default is inside its own range


def test_defaults_are_the_dataclass_defaults():
    vehicle, estimator, prediction, warning, inputs = params.configs_from_parameters({})
    assert vehicle == PRESETS["paper_loaded"]
    assert estimator == EstimatorConfig()
    assert prediction == PredictionConfig()
    assert warning == WarningConfig()
    assert inputs == InputConfig()
    assert params.pipeline_configs({})[:5] == (vehicle, estimator, prediction, warning, inputs)
    assert params.load_estimation_from_parameters({}) == LoadEstimationConfig()
    assert params.pipeline_configs({})[5] == LoadEstimationConfig()


def test_load_estimation_parameters():
    table = params.parameter_table()
    for f in fields(LoadEstimationConfig):
        spec = table[f"load_estimation.{f.name}"]
        assert spec.default == f.default and spec.group == "load_estimation"
        assert spec.read_only == (f.name in params.LOAD_ESTIMATION_READ_ONLY)
    assert table["load_estimation.method"].choices == ("rls", "ekf")
    assert table["load_estimation.min_roll_moment_arm"].unit == "m"
    config = params.load_estimation_from_parameters({
        "load_estimation.enabled": True, "load_estimation.method": "ekf",
        "load_estimation.forgetting_time": 60})
    assert config == LoadEstimationConfig(enabled=True, method="ekf", forgetting_time=60.0)
    with pytest.raises(ValueError, match=r"load_estimation\.band_low .* below"):
        params.configs_from_parameters({"load_estimation.band_low": 2.0,
                                        "load_estimation.band_high": 1.0})
    with pytest.raises(ValueError, match=r"load_estimation\.max_ltr = 3.0 is outside .*"
                                         r"\[0.05, 2\]"):
        params.configs_from_parameters({"load_estimation.max_ltr": 3.0})


@pytest.mark.parametrize("use_roll_rate", [True, False])
def test_load_estimation_rejected_with_a_chassis_imu(use_roll_rate):
    flat = {"load_estimation.enabled": True, "imu.mounting": "chassis",
            "imu.use_roll_rate": use_roll_rate}
    for function in (params.configs_from_parameters, params.pipeline_configs):
        with pytest.raises(ValueError, match=r"load_estimation\.enabled = true .*imu\.mounting "
                                             r"= 'chassis'"):
            function(flat)
    params.configs_from_parameters({**flat, "load_estimation.enabled": False,
                                    "imu.use_roll_rate": False})


def test_preset_sets_vehicle_defaults_and_explicit_values_override():
    assert params.parameter_table("paper_unloaded")["vehicle.mass"].default == 4665.0
    vehicle, *_ = params.configs_from_parameters({"vehicle_preset": "paper_unloaded",
                                                  "vehicle.roll_moment_arm": 0.6})
    assert vehicle == PRESETS["paper_unloaded"].with_values(roll_moment_arm=0.6)


def test_read_only_are_the_structural_parameters():
    ro = {n for n, s in params.parameter_table().items() if s.read_only}
    assert ro == {"vehicle_preset", "imu.mounting", "imu.use_roll_rate", "steering.type",
                  "speed.type"} | {f"load_estimation.{n}" for n in
                                   params.LOAD_ESTIMATION_READ_ONLY}
    assert {"load_estimation.enabled", "load_estimation.method", "load_estimation.empty_preset",
            "load_estimation.full_preset"} <= ro
    assert all(s.runtime != s.read_only for s in params.parameter_table().values())


@pytest.mark.parametrize("name", sorted(params.ESTIMATOR_RANGES))
def test_estimator_ranges_match_the_dataclass(name):
    low, high, _ = params.ESTIMATOR_RANGES[name]
    EstimatorConfig(**{name: low})
    EstimatorConfig(**{name: high})
    step = 1 if isinstance(low, int) else 1e-6 * max(1.0, abs(high))
    for bad in (low - step, high + step):
        with pytest.raises(ValueError, match=f"filter.{name}"):
            EstimatorConfig(**{name: bad})


@pytest.mark.parametrize("field_name", sorted(params.INPUT_PARAMETERS))
def test_input_ranges_match_the_dataclass(field_name):
    _, _, low, high = params.INPUT_PARAMETERS[field_name]
    InputConfig(**{field_name: low})
    InputConfig(**{field_name: high})
    for bad in (low - 1e-6 * max(1.0, abs(low)), high * (1 + 1e-6)):
        with pytest.raises(ValueError, match=field_name):
            InputConfig(**{field_name: bad})


def test_lever_arm_range_matches_the_mounting():
    low, high = params.LEVER_ARM_RANGE
    ImuMounting(lever_arm=low)
    ImuMounting(lever_arm=high)
    with pytest.raises(ValueError, match="imu.lever_arm"):
        ImuMounting(lever_arm=high + 1e-6)


def test_noise_and_derived_ranges_reject_just_outside():
    table = params.parameter_table()
    for spec in table.values():
        if spec.type != "double" or spec.high is None:
            continue
        with pytest.raises(ValueError, match=spec.name.replace(".", r"\.")):
            params.configs_from_parameters({spec.name: spec.high * 1.01 + 1e-3})
    with pytest.raises(ValueError, match=r"filter\.steer_psd.*\(0, 1\]"):
        params.configs_from_parameters({"filter.steer_psd": 0.0})


@pytest.mark.parametrize("name, value, pattern", [
    ("vehicle.mass", -1.0, r"vehicle\.mass = -1.0 is outside .* \[100, 200000\] kg"),
    ("steering.ratio", 0.0, r"steering\.ratio = 0.0 .*\[0.05, 100\]"),
    ("imu.rotation", [0.0, 0.0, 4.0], r"imu\.rotation .*\[-3.14159, 3.14159\] rad"),
    ("prediction.steering", "sideways", r"prediction\.steering = 'sideways' must be one of"),
    ("vehicle_preset", "bus", r"vehicle_preset = 'bus' must be one of"),
    ("filter.max_consecutive_rejections", 2.5, r"filter\.max_consecutive_rejections must be"),
    ("input_timeout", math.nan, r"input_timeout = nan"),
    ("imu.use_roll_rate", 1, r"imu\.use_roll_rate must be of type bool"),
])
def test_rejection_messages_name_parameter_and_range(name, value, pattern):
    with pytest.raises(ValueError, match=pattern):
        params.configs_from_parameters({name: value})


def test_cross_field_rules_are_enforced():
    with pytest.raises(ValueError, match="vehicle.sprung_mass"):
        params.configs_from_parameters({"vehicle.sprung_mass": 9000.0})
    with pytest.raises(ValueError, match="use_roll_rate"):
        params.configs_from_parameters({"imu.mounting": "chassis"})
    _, est, *_ = params.configs_from_parameters({"imu.mounting": "chassis",
                                                 "imu.use_roll_rate": False})
    assert not est.mounting.has_roll_rate
    with pytest.raises(ValueError, match="warning.critical_time"):
        params.configs_from_parameters({"warning.critical_time": 3.0})


def test_integers_are_accepted_for_doubles_offline():
    _, _, _, _, inputs = params.configs_from_parameters({"steering.ratio": 20})
    assert inputs.steering_ratio == 20.0 and isinstance(inputs.steering_ratio, float)


def test_unknown_parameters_flags_typos_only():
    flat = {"vehicle.mas": 1.0, "use_sim_time": True, "filter.min_sped": 2.0, "max_gap": 0.2}
    assert params.unknown_parameters(flat) == ["filter.min_sped", "vehicle.mas"]


def test_flat_parameters_from_yaml_later_files_win(tmp_path):
    a = tmp_path / "a.yaml"
    b = tmp_path / "b.yaml"
    a.write_text("/**:\n  ros__parameters:\n    vehicle_preset: paper_unloaded\n"
                 "    vehicle:\n      mass: 5000.0\n    filter.min_speed: 4.0\n")
    b.write_text("roll_predictor:\n  ros__parameters:\n    vehicle.mass: 5100.0\n"
                 "    imu:\n      rotation: [0.0, 0.0, 3.14159]\n")
    flat = params.flat_parameters_from_yaml([a, b])
    assert flat == {"vehicle_preset": "paper_unloaded", "vehicle.mass": 5100.0,
                    "filter.min_speed": 4.0, "imu.rotation": [0.0, 0.0, 3.14159]}
    vehicle, est, *_, inputs = params.configs_from_parameters(flat)
    assert vehicle == PRESETS["paper_unloaded"].with_values(mass=5100.0)
    assert est.min_speed == 4.0 and inputs.imu_rotation == (0.0, 0.0, 3.14159)


def test_config_roll_predictor_yaml_is_current_and_complete():
    text = (REPO / "config" / "roll_predictor.yaml").read_text()
    assert text == params.defaults_yaml(), \
        "regenerate: python -m roll_predictor.params yaml > config/roll_predictor.yaml"
    flat = params.flatten(ros_parameters(yaml.safe_load(text)))
    expected = {k: v for k, v in params.defaults().items() if not k.startswith("vehicle.")}
    expected["imu.rotation"] = list(expected["imu.rotation"])
    assert flat == expected
    for name, value in flat.items():  # floats written as floats
        assert type(value) is type(expected[name]), name
    # The vehicle block is commented out (preset values); uncommented it is the preset.
    uncommented = yaml.safe_load(re.sub(r"^(\s*)# (vehicle:|\w+: -?[0-9][0-9.e+-]*)$",
                                        r"\1\2", text, flags=re.M))
    assert params.flatten(ros_parameters(uncommented))["vehicle.mass"] == 7660.0


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_vehicle_config_files(preset):
    path = REPO / "config" / f"{preset}.yaml"
    flat = params.flat_parameters_from_yaml([REPO / "config" / "roll_predictor.yaml", path])
    vehicle, *_ = params.configs_from_parameters(flat)
    assert vehicle == PRESETS[preset]
    assert all(isinstance(v, float) for k, v in flat.items() if k.startswith("vehicle."))


def test_launch_file_is_valid_python():
    path = REPO / "launch" / "roll_predictor.launch.py"
    tree = ast.parse(path.read_text(), filename=str(path))
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in names


def test_readme_documents_every_parameter():
    readme = (REPO / "README.md").read_text()
    assert "## ROS 2 node" in readme
    missing = [n for n in params.parameter_table() if f"`{n}`" not in readme]
    assert not missing, f"README lacks parameters {missing}"
    rows = [line for line in readme.splitlines() if line.startswith("| `")]
    for spec in params.parameter_table().values():  # type and flags of every row
        row = next(r for r in rows if r.startswith(f"| `{spec.name}` |"))
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        assert cells[1] == spec.type, (spec.name, "regenerate: python -m roll_predictor.params")
        assert cells[-2:] == ["yes" if spec.read_only else "no", "yes" if spec.runtime
                              else "no"], spec.name
