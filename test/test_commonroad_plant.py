"""The CommonRoad medium truck as a truth plant (roll_predictor.plant.commonroad).

Its parameters are the shared file's, its physics those the file identified (roll gradient,
understeer gradient), its signs REP-103's, and a held-steer fork from a recorded state
continues the run it was forked from.
"""

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("vehiclemodels")

from roll_predictor.model.vehicle import load_yaml  # noqa: E402
from roll_predictor.plant import SensorConfig, fishhook, simulate  # noqa: E402
from roll_predictor.plant.commonroad import (  # noqa: E402
    CommonRoadConfig,
    CommonRoadPlant,
    commonroad_vehicle,
    truck_data,
    truck_parameters,
)
from roll_predictor.plant.kinds import make_plant, plant_name  # noqa: E402
from roll_predictor.plant.oracle import HeldSteerOracle  # noqa: E402
from roll_predictor.plant.scenarios import (  # noqa: E402
    KMH,
    Manoeuvre,
    PiecewiseLinear,
    Scenario,
    constant,
    low_speed_turns,
)
from roll_predictor.plant.simulate import _arrays  # noqa: E402

TRUCK = commonroad_vehicle()
COMMONROAD_YAML = Path(__file__).resolve().parents[1] / "config" / "commonroad_medium_truck.yaml"
CONFIG = CommonRoadConfig()


def test_every_change_of_the_parameter_file_is_applied():
    p = truck_parameters()
    for change in truck_data()["parameter_changes_vs_parameters_vehicle3"]:
        owner = p.tire if change["param"] in ("p_hy1", "p_vy1") else p
        assert getattr(owner, change["param"]) == change["new"], change["param"]
    assert p.h_raf == p.h_rar == 0.0  # the roll axis on the ground, as the file says


def test_the_config_yaml_is_the_files_equivalent_linear_truck():
    assert load_yaml(COMMONROAD_YAML) == TRUCK
    assert TRUCK.roll_center_height == 0.0
    assert isinstance(make_plant(TRUCK, CONFIG), CommonRoadPlant)
    assert plant_name(CONFIG) == "commonroad"


def _steady(steer, speed=60.0 * KMH, duration=8.0):
    man = Manoeuvre("steady", duration, constant(speed),
                    PiecewiseLinear([(0.5, 0.0), (2.0, steer)]), constant(0.0))
    rec, rolled, _ = CommonRoadPlant(TRUCK, CONFIG).run(man, {"all": (5, 0)})
    assert not rolled
    a = _arrays(rec["all"])
    last = a["t"] >= duration - 1.5
    return {k: float(np.mean(a[k][last])) for k in ("ay", "roll", "yaw_rate", "steer", "speed")}


def test_roll_and_understeer_gradients_are_the_files_at_60_kmh():
    ident = truck_data()["equivalent_linear_notes"]["identified_from_simulation_60kmh"]
    s = _steady(0.013)
    assert s["ay"] == pytest.approx(ident["at_ay"], abs=0.1)  # a left turn: a_y > 0
    assert math.degrees(s["roll"]) / s["ay"] == pytest.approx(
        ident["roll_gradient_deg_per_mps2"], rel=0.02)  # > 0: right side down, outward
    understeer = (s["steer"] - TRUCK.wheelbase * s["yaw_rate"] / s["speed"]) / s["ay"]
    # the file's figure is m/L (l_r/K_f - l_f/K_r) of its identified axles; nearly neutral
    assert understeer == pytest.approx(ident["understeer_gradient_rad_per_mps2"], abs=5e-5)
    assert s["speed"] == pytest.approx(60.0 * KMH, abs=0.02)  # the speed input follows


@pytest.fixture(scope="module")
def hook():
    scenario = fishhook(math.radians(4.0), 65.0 * KMH, name="fh4")
    return scenario, simulate(scenario, TRUCK, sensors=SensorConfig(noise=False), config=CONFIG)


def test_fishhook_signs_loads_and_imu(hook):
    _, result = hook
    tr, imu = result.truth, result.imu
    assert result.plant_state.shape == (len(tr["t"]), 30)
    left = tr["steer"] > 0.03
    assert np.all(tr["ltr"][left] > 0.0) and np.all(tr["roll"][left] > 0.0)
    assert np.all(imu["acc_y"][left] > 0.0) and np.all(imu["gyro_z"][left] > 0.0)
    total = tr["fz_fl"] + tr["fz_fr"] + tr["fz_rl"] + tr["fz_rr"]
    assert np.allclose(total, TRUCK.mass * 9.81, rtol=0.05)
    ltr = ((tr["fz_fr"] + tr["fz_rr"]) - (tr["fz_fl"] + tr["fz_rl"])) / total
    assert np.allclose(ltr, tr["ltr"])
    assert 0.9 < np.max(np.abs(tr["ltr"])) <= 1.0  # the counter-steer nearly lifts it
    rest = tr["t"] < 0.9
    assert np.allclose(imu["acc_z"][rest], 9.81, atol=0.02)
    assert np.allclose(tr["speed"], 65.0 * KMH, atol=0.1)


def test_a_fork_with_the_runs_own_steering_continues_the_run(hook):
    scenario, result = hook
    tr = result.truth
    oracle = HeldSteerOracle(scenario, TRUCK, CONFIG, horizon=1.0, limit=0.99)
    hold = np.flatnonzero((tr["t"] > 3.0) & (tr["t"] < 4.0))  # the -A hold of the fishhook
    i = int(hold[0])
    fork = oracle.fork(tr, i, result.plant_state[i])
    assert fork.time_to_rollover is None
    later = np.abs(tr["ltr"][i:i + 100])
    assert fork.peak_ltr == pytest.approx(np.max(later), abs=0.005)


def test_bank_and_unstable_speeds_are_refused():
    def banked(vehicle, seed=0, config=CONFIG):
        return Manoeuvre("banked", 1.0, constant(20.0), lambda t, s, v: 0.0, constant(0.05))

    with pytest.raises(ValueError, match="no road bank"):
        simulate(Scenario("banked", "test", banked), TRUCK, config=CONFIG)
    with pytest.raises(ValueError, match="commonroad.dt"):
        simulate(low_speed_turns(3.0, 20.0), TRUCK, config=CONFIG)


def test_simulate_command_runs_the_commonroad_truck(tmp_path, capsys):
    from roll_predictor.cli import main

    assert main(["simulate", "fishhook", "--plant", "commonroad",
                 "-o", str(tmp_path / "bag")]) == 0
    out = capsys.readouterr().out
    assert "on the commonroad plant" in out and "linear equivalent" in out
    assert (tmp_path / "bag" / "metadata.yaml").exists()
