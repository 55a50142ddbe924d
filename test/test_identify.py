"""Parameter identification on the truth plant: acceptance, identifiability, CLI, standstill."""

import math

import numpy as np
import pytest
from conftest import ESTIMATE_ONLY
from plant_runs import core_run, simulation

from roll_predictor.cli import main
from roll_predictor.identify import (
    IdentifyConfig,
    as_recording,
    continuous_batch,
    identify,
    load_recording,
    parse_assignments,
)
from roll_predictor.learning.settings import LoadEstimationConfig
from roll_predictor.model.discrete import zoh
from roll_predictor.model.vehicle import GRAVITY, PRESETS, load_yaml, save_yaml
from roll_predictor.model.yaw_roll import continuous_matrices
from roll_predictor.offline import run_core
from roll_predictor.plant import simulate, standstill, write_csv

#: The acceptance parameters and the plant's linearised values they are compared with: the
#: small-signal cornering stiffness per tyre at the static axle load and K_phi, i.e. Table 1.
ACCEPTANCE = ("front_cornering_stiffness", "rear_cornering_stiffness", "roll_stiffness")


@pytest.fixture(scope="module")
def driving():
    """60 s of normal driving per preset and its identification from the preset."""
    out = {}
    for name in ("paper_loaded", "paper_unloaded"):
        run = simulation("normal_driving", name, seed=1)
        out[name] = (run, identify([run], PRESETS[name]))
    return out


#: The filter configured as it is: learning off.
AS_CONFIGURED = {"prediction_config": ESTIMATE_ONLY,
                 "load_estimation_config": LoadEstimationConfig(enabled=False)}


def roll_rmse(core):
    """Roll RMSE [rad] of a core run over its active steps."""
    ok = core["active"]
    return float(np.sqrt(np.mean((core["phi"][ok] - core["truth_roll"][ok]) ** 2)))


@pytest.mark.parametrize("name", ["paper_loaded", "paper_unloaded"])
def test_normal_driving_recovers_stiffnesses(driving, name):
    _, result = driving[name]
    truth = PRESETS[name]
    for parameter in ACCEPTANCE:
        est = result.estimate(parameter)
        assert est.identifiable, (parameter, est.reason)
        assert abs(est.value / getattr(truth, parameter) - 1.0) < 0.10, (parameter, est.value)
        assert est.lower < est.value < est.upper
        assert getattr(result.vehicle, parameter) == est.value
    # Load transfer makes the effective axle stiffness a little lower, never higher.
    for parameter in ACCEPTANCE[:2]:
        assert result.estimate(parameter).value < getattr(truth, parameter)
    assert "front_cornering_stiffness" in result.format_table()


@pytest.mark.parametrize("name", ["paper_loaded", "paper_unloaded"])
def test_identified_vehicle_keeps_filter_accuracy(driving, name):
    run, result = driving[name]
    identified = run_core(run, result.vehicle, **AS_CONFIGURED)
    preset = core_run("normal_driving", name, seed=1, prediction=ESTIMATE_ONLY,
                      load_estimation=AS_CONFIGURED["load_estimation_config"])
    ratio = roll_rmse(identified) / roll_rmse(preset)
    assert ratio <= 1.2, ratio


def test_nuisance_offsets_match_the_sensors(driving):
    run, result = driving["paper_loaded"]
    sensors = run.sensors
    offset, _ = result.nuisance["steering_offset[0]"]
    assert offset == pytest.approx(sensors.steering_offset, abs=5e-4)
    assert result.nuisance["acc_y_bias[0]"][0] == pytest.approx(sensors.acc_y_bias, abs=0.03)
    assert result.nuisance["gyro_x_bias[0]"][0] == pytest.approx(sensors.gyro_x_bias, abs=5e-4)


def test_straight_driving_declares_stiffnesses_unidentifiable():
    vehicle = PRESETS["paper_loaded"]
    result = identify([simulation("straight", "paper_loaded", seed=1)], vehicle)
    assert set(ACCEPTANCE[:2]) <= set(result.unidentifiable)
    for p in result.parameters:
        assert "excitation" in p.reason and math.isnan(p.value)
    assert result.vehicle == vehicle
    table = result.format_table()
    assert "not identifiable" in table and "too little excitation" in table


def test_fix_is_respected_and_yaml_loads_back(driving, tmp_path):
    run, _ = driving["paper_unloaded"]
    base = PRESETS["paper_unloaded"]
    config = IdentifyConfig(fit=("front_cornering_stiffness", "rear_cornering_stiffness"))
    result = identify([run], base, config, fixed={"rear_cornering_stiffness": 30000.0})
    assert [p.name for p in result.parameters] == ["front_cornering_stiffness"]
    assert result.vehicle.rear_cornering_stiffness == 30000.0
    assert result.fixed == {"rear_cornering_stiffness": 30000.0}
    path = tmp_path / "vehicle.yaml"
    save_yaml(result.vehicle, path)
    assert load_yaml(path) == result.vehicle


def test_batched_model_matches_model_and_discrete():
    vehicle = PRESETS["paper_loaded"]
    speeds = np.array([8.0, 20.0, 31.0])
    a, b, *_ = continuous_batch(vehicle, speeds)
    f, g = zoh(a, b, 0.02)  # the stack in one batched exponential
    for i, v in enumerate(speeds):
        a1, b1 = continuous_matrices(vehicle, v)
        f1, g1 = zoh(a1, b1, 0.02)
        np.testing.assert_allclose(a[i], a1, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(f[i], f1, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(g[i], g1, rtol=1e-10, atol=1e-14)


def test_parse_assignments():
    assert parse_assignments(["mass=7000", "roll_moment_arm = 0.8"]) == {
        "mass": 7000.0, "roll_moment_arm": 0.8}
    for bad in ("mass", "weight=3", "mass=heavy"):
        with pytest.raises(ValueError):
            parse_assignments([bad])


def test_standstill_offset_and_mount_roll():
    vehicle = PRESETS["paper_loaded"]
    run = simulate(standstill(duration=3.0), vehicle, seed=2)
    result = identify([run], vehicle)
    (still,) = result.standstill
    assert still.acc_y_offset == pytest.approx(run.sensors.acc_y_bias, abs=0.01)
    assert still.gyro_x_offset == pytest.approx(run.sensors.gyro_x_bias, abs=5e-4)
    assert still.gyro_z_offset == pytest.approx(run.sensors.gyro_z_bias, abs=5e-4)
    # Roll the IMU by 2 deg about x: the apparent mount roll adds the offset's angle.
    rec = as_recording(run)
    roll = math.radians(2.0)
    acc_y, acc_z = rec.imu["acc_y"], rec.imu["acc_z"]
    imu = dict(rec.imu, acc_y=math.cos(roll) * acc_y + math.sin(roll) * acc_z,
               acc_z=-math.sin(roll) * acc_y + math.cos(roll) * acc_z)
    rolled = identify([rec.__class__(rec.name, imu, rec.steering, rec.speed)], vehicle)
    expected = roll + math.atan2(run.sensors.acc_y_bias, GRAVITY)
    assert rolled.standstill[0].mount_roll == pytest.approx(expected, abs=1e-3)
    assert "mount roll" in rolled.format_table()


def test_cli_on_csv_directory(driving, tmp_path, capsys):
    run, _ = driving["paper_unloaded"]
    write_csv(run, tmp_path / "run")
    out_yaml, plot = tmp_path / "vehicle.yaml", tmp_path / "fit.png"
    code = main(["identify", str(tmp_path / "run"), "--preset", "paper_unloaded",
                 "--fit", "front_cornering_stiffness,rear_cornering_stiffness,roll_stiffness",
                 "--fix", "roll_damping=25000", "-o", str(out_yaml), "--plot", str(plot)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "identifiable" in out and "roll_stiffness" in out and f"wrote {out_yaml}" in out
    vehicle = load_yaml(out_yaml)
    assert vehicle.roll_damping == 25000.0
    truth = PRESETS["paper_unloaded"]
    assert abs(vehicle.front_cornering_stiffness / truth.front_cornering_stiffness - 1) < 0.1
    assert plot.stat().st_size > 10000


def test_cli_rejects_bad_input(tmp_path, capsys):
    code = main(["identify", str(tmp_path), "--fix", "wheels=6"])
    assert code == 2 and "--fix" in capsys.readouterr().err


def test_bag_input_matches_csv(tmp_path):
    pytest.importorskip("rosbags")
    from roll_predictor.bag.io import write_simulation

    run = simulate(standstill(duration=3.0), PRESETS["paper_unloaded"], seed=3)
    write_simulation(run, tmp_path / "bag")
    rec, ref = load_recording(tmp_path / "bag"), as_recording(run)
    for key in ("gyro_x", "gyro_z", "acc_y", "acc_z"):
        np.testing.assert_allclose(rec.imu[key], ref.imu[key], atol=1e-12)
    np.testing.assert_allclose(rec.steering["angle"], ref.steering["angle"], atol=1e-12)
    result = identify([rec], PRESETS["paper_unloaded"])
    assert len(result.standstill) == 1 and result.trace is None
    assert "no driving segment" in result.parameters[0].reason
