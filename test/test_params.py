"""The core parameter table against the dataclasses, YAML loading and rejection messages."""

import ast
import compileall
import math
import os
import re
import shutil
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from roll_predictor import params
from roll_predictor.configs import Configs
from roll_predictor.estimation.estimator import EstimatorConfig, FilterNoise
from roll_predictor.estimation.measurement import ImuMounting
from roll_predictor.estimation.plausibility import PlausibilityConfig
from roll_predictor.inputs import InputConfig
from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.vehicle import FIELD_NAMES, PRESETS, VehicleParams, ros_parameters
from roll_predictor.prediction.horizon import PredictionConfig
from roll_predictor.prediction.warning import WarningConfig
from roll_predictor.ranges import declaration, kind, parameter_name

REPO = Path(__file__).resolve().parents[1]


def test_every_dataclass_field_has_a_parameter():
    table = params.parameter_table()
    expected = ([f"vehicle.{n}" for n in FIELD_NAMES]
                + [f"filter.{f.name}" for f in fields(FilterNoise)]
                + [f"filter.{n}" for n in ("min_speed", "standstill_speed", "speed_hysteresis",
                                           "gate_threshold", "max_consecutive_rejections",
                                           "initial_bias_std", "initial_bank_std",
                                           "restart_settle_time")]
                + [f"prediction.{f.name}" for f in fields(PredictionConfig)]
                + [f"warning.{f.name}" for f in fields(WarningConfig)]
                + [f"load_estimation.{f.name}" for f in fields(LoadEstimationConfig)]
                + ["vehicle_preset", "imu.mounting", "imu.lever_arm", "imu.cab_roll_gradient",
                   "imu.rotation",
                   "imu.use_roll_rate", "steering.type", "steering.joint_name",
                   "steering.ratio", "steering.offset", "steering.delay", "speed.delay",
                   "imu.pitch_compensation", "speed.type", "input_timeout",
                   "max_gap", "backward_jump", "filter.rate", "diagnostics_period",
                   "frame_id"]
                + [f"plausibility.{f.name}" for f in fields(PlausibilityConfig)])
    assert sorted(table) == sorted(expected)
    for spec in table.values():
        assert spec.type in params.TYPES and spec.group in params.GROUPS
        assert spec.description and "``" not in spec.description, spec.name
        spec.check(spec.default)  # every default is inside its own range


def test_defaults_are_the_dataclass_defaults():
    configs = params.configs_from_parameters({})
    assert configs.vehicle == PRESETS["paper_loaded"]
    assert configs.estimator == EstimatorConfig()
    assert configs.prediction == PredictionConfig()
    assert configs.warning == WarningConfig()
    assert configs.inputs == InputConfig()
    assert configs.load_estimation == LoadEstimationConfig()
    assert configs == Configs(PRESETS["paper_loaded"])
    assert tuple(configs.by_group()) == params.GROUPS[:-1]


def test_load_estimation_parameters():
    table = params.parameter_table()
    for f in fields(LoadEstimationConfig):
        spec = table[f"load_estimation.{f.name}"]
        assert spec.default == f.default and spec.group == "load_estimation"
        assert spec.read_only == (f.name in params.LOAD_ESTIMATION_READ_ONLY)
    assert table["load_estimation.min_roll_moment_arm"].unit == "m"
    config = params.configs_from_parameters({
        "load_estimation.enabled": True, "load_estimation.forgetting_time": 60}).load_estimation
    assert config == LoadEstimationConfig(enabled=True, forgetting_time=60.0)
    with pytest.raises(ValueError, match=r"load_estimation\.band_low .* below"):
        params.configs_from_parameters({"load_estimation.band_low": 2.0,
                                        "load_estimation.band_high": 1.0})
    with pytest.raises(ValueError, match=r"load_estimation\.max_ltr = 3.0 is outside .*"
                                         r"\[0.05, 2\]"):
        params.configs_from_parameters({"load_estimation.max_ltr": 3.0})


@pytest.mark.parametrize("mounting, use_roll_rate", [("chassis", False), ("body", False)])
def test_load_estimation_without_a_roll_gyro_learns_nothing_and_says_why(mounting, use_roll_rate):
    configs = params.configs_from_parameters({"imu.mounting": mounting,
                                              "imu.use_roll_rate": use_roll_rate})
    assert configs.load_estimation.enabled  # the default
    pipeline = configs.pipeline()
    assert pipeline.load is None
    assert "needs the roll-rate gyro" in pipeline.adaptation.reason
    assert "disabled" in params.configs_from_parameters(
        {"load_estimation.enabled": False}).pipeline().adaptation.reason


def test_preset_sets_vehicle_defaults_and_explicit_values_override():
    assert params.parameter_table("paper_unloaded")["vehicle.mass"].default == 4665.0
    vehicle = params.configs_from_parameters({"vehicle_preset": "paper_unloaded",
                                              "vehicle.roll_moment_arm": 0.6}).vehicle
    assert vehicle == PRESETS["paper_unloaded"].with_values(roll_moment_arm=0.6)


def test_read_only_are_the_structural_parameters():
    ro = {n for n, s in params.parameter_table().items() if s.read_only}
    assert ro == {"vehicle_preset", "imu.mounting", "imu.use_roll_rate", "imu.cab_roll_gradient",
                  "steering.type", "speed.type"} | {f"load_estimation.{n}" for n in
                                   params.LOAD_ESTIMATION_READ_ONLY}
    assert {"load_estimation.enabled", "load_estimation.band_low",
            "load_estimation.arm_prior_std"} <= ro
    assert all(s.runtime != s.read_only for s in params.parameter_table().values())


#: Every declared range of the core and node configurations, as (class, field).
RANGED = [(cls, f) for cls in (ImuMounting, FilterNoise, EstimatorConfig, InputConfig,
                               PredictionConfig, WarningConfig, LoadEstimationConfig,
                               params.NodeConfig)
          for f in fields(cls) if (d := declaration(f)) is not None and d.high is not None]


@pytest.mark.parametrize("cls, f", RANGED, ids=[f"{c.__name__}.{f.name}" for c, f in RANGED])
def test_declared_ranges_are_enforced_at_construction(cls, f):
    declared, name = declaration(f), parameter_name(cls, f)

    def make(value):
        return cls(**{f.name: (value,) * len(f.default) if isinstance(f.default, tuple)
                      else value})

    step = 1 if kind(f) == "integer" else 1e-6 * max(1.0, abs(declared.high))
    bad = [declared.high + step, math.nan]
    if declared.low is not None:
        bad.append(declared.low if declared.low_exclusive else declared.low - step)
    for value in bad:
        with pytest.raises(ValueError, match=re.escape(name) + r" .*allowed range|must be"):
            make(value)
    if cls in (ImuMounting, FilterNoise, EstimatorConfig, InputConfig):  # no cross-field rules
        make(declared.high)
        if declared.low is not None and not declared.low_exclusive:
            make(declared.low)


def test_every_configuration_field_is_declared():
    for cls in (VehicleParams, ImuMounting, FilterNoise, EstimatorConfig, InputConfig,
                PlausibilityConfig, PredictionConfig, WarningConfig, LoadEstimationConfig,
                params.NodeConfig):
        for f in fields(cls):
            assert declaration(f) is not None or f.name in ("mounting", "noise",
                                                            "plausibility"), f.name
            if declaration(f) is not None:
                assert declaration(f).description, f.name


def test_table_is_generated_from_compiled_files_only(tmp_path):
    """The table needs no source: units and descriptions are field metadata (.pyc install)."""
    package = tmp_path / "roll_predictor"
    shutil.copytree(REPO / "roll_predictor", package,
                    ignore=shutil.ignore_patterns("__pycache__"))
    assert compileall.compile_dir(package, legacy=True, quiet=1)
    for source in package.rglob("*.py"):
        source.unlink()
    code = ("import sys, roll_predictor.params as p; assert p.__file__.endswith('.pyc'), "
            "p.__file__; sys.stdout.write(p.markdown_table() + p.defaults_yaml())")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, check=True, env={**os.environ, "PYTHONPATH": str(tmp_path)})
    assert out.stdout == params.markdown_table() + params.defaults_yaml()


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
    est = params.configs_from_parameters({"imu.mounting": "chassis",
                                          "imu.use_roll_rate": False}).estimator
    assert not est.mounting.has_roll_rate
    with pytest.raises(ValueError, match="warning.critical_time"):
        params.configs_from_parameters({"warning.critical_time": 3.0})


def test_integers_are_accepted_for_doubles_offline():
    inputs = params.configs_from_parameters({"steering.ratio": 20}).inputs
    assert inputs.steering_ratio == 20.0 and isinstance(inputs.steering_ratio, float)


def test_unknown_parameters_flags_typos_only():
    flat = {"vehicle.mas": 1.0, "use_sim_time": True, "filter.min_sped": 2.0, "max_gap": 0.2,
            "vehicle_presett": "paper_loaded", "qos_overrides./diagnostics.publisher.depth": 5}
    assert params.unknown_parameters(flat) == ["filter.min_sped", "vehicle.mas",
                                               "vehicle_presett"]
    assert params.unknown_parameters_text(["vehicle.masss", "filter.foo"]) == \
        "vehicle.masss (did you mean vehicle.mass?), filter.foo"


def test_retired_learner_settings_are_unknown_and_say_what_to_do():
    table = params.parameter_table()
    assert not set(params.RETIRED) & set(table)
    assert params.unknown_parameters({"load_estimation.model": "configured"}) == \
        ["load_estimation.model"]
    assert params.unknown_parameters_text(["load_estimation.model"]) == \
        "load_estimation.model (removed: the roll-gradient learner is the only one; delete it)"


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
    configs = params.configs_from_parameters(flat)
    vehicle, est, inputs = configs.vehicle, configs.estimator, configs.inputs
    assert vehicle == PRESETS["paper_unloaded"].with_values(mass=5100.0)
    assert est.min_speed == 4.0 and inputs.imu_rotation == (0.0, 0.0, 3.14159)


def test_config_roll_predictor_yaml_is_current_and_complete():
    text = (REPO / "config" / "roll_predictor.yaml").read_text()
    assert text == params.defaults_yaml(), \
        "regenerate: python -m roll_predictor.params yaml > config/roll_predictor.yaml"
    flat = params.flatten(ros_parameters(yaml.safe_load(text)))
    expected = {k: v for k, v in params.defaults().items() if not k.startswith("vehicle.")}
    expected = {k: list(v) if isinstance(v, tuple) else v for k, v in expected.items()}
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
    vehicle = params.configs_from_parameters(flat).vehicle
    assert vehicle == PRESETS[preset]
    assert all(isinstance(v, float) for k, v in flat.items() if k.startswith("vehicle."))


def test_launch_file_is_valid_python():
    path = REPO / "launch" / "roll_predictor.launch.py"
    tree = ast.parse(path.read_text(), filename=str(path))
    names = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in names


def test_parameter_reference_is_the_generated_table():
    text = (REPO / "docs" / "parameters.md").read_text()
    assert text == params.markdown_table(), (
        "docs/parameters.md is stale; regenerate: "
        "python -m roll_predictor.params markdown > docs/parameters.md")


def test_readme_main_parameters_are_real_with_their_defaults():
    readme = (REPO / "README.md").read_text()
    section = readme.split("### Main parameters", 1)[1].split("\n#", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    assert 10 <= len(rows) <= 15, "README's short table lists the 10-15 parameters set first"
    reference = {line.split(" | ")[0][3:-1]: line.split(" | ")[2]
                 for line in params.markdown_table().splitlines() if line.startswith("| `")}
    for row in rows:
        name, default = row.split(" | ")[0][3:-1], row.split(" | ")[1]
        assert name in params.parameter_table(), f"README names unknown parameter {name}"
        assert default == reference[name], (name, default, "default in docs/parameters.md:",
                                            reference[name])
