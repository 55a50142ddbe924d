"""The mismatch family's plant pieces: cab-mounted IMU, low-speed turns, off-nominal vehicles."""

import math

import numpy as np
import pytest
from conftest import ESTIMATE_ONLY

from roll_predictor.model.vehicle import GRAVITY, PRESETS
from roll_predictor.plant import CabConfig, SensorConfig, simulate, standstill
from roll_predictor.plant.accuracy import case_accuracy
from roll_predictor.plant.baselines import calibrated_kinematic_roll, standstill_offset
from roll_predictor.plant.cab import cab_roll
from roll_predictor.plant.mismatch import (
    CAB_CASES,
    LOW_SPEED_SCENARIOS,
    PARAMETER_CASES,
    MismatchCase,
    family,
    off_nominal,
)
from roll_predictor.plant.scenarios import low_speed_turns

LOADED = PRESETS["paper_loaded"]
IDEAL = SensorConfig(noise=False)


def test_cab_mode_has_its_gradient_and_frequency():
    cab = CabConfig(roll_gradient=math.radians(1.0), frequency=2.0, damping_ratio=0.1)
    t = np.arange(0.0, 20.0, 0.002)
    force = np.where(t > 1.0, 2.0, 0.0)
    psi, _, psidd = cab_roll(t, force, np.zeros_like(t), cab)
    assert psi[-1] == pytest.approx(math.radians(2.0), rel=1e-3)
    # lightly damped step response: the first peak comes after half a damped period
    peak = t[np.argmax(psi)] - 1.0
    damped = 2.0 * math.sqrt(1.0 - 0.1 ** 2)
    assert peak == pytest.approx(0.5 / damped, abs=0.01)
    smooth = (np.abs(t - 1.0) > 0.02) & (t > 0.02) & (t < 19.98)  # away from the step
    assert np.allclose(np.gradient(np.gradient(psi, t), t)[smooth], psidd[smooth], atol=2e-3)


def test_cab_imu_sees_cab_plus_frame_roll():
    cab = CabConfig(roll_gradient=math.radians(1.2), frequency=2.5)
    frame = simulate("steady_turn", LOADED, sensors=IDEAL)
    cabbed = simulate("steady_turn", LOADED, sensors=IDEAL, cab=cab)
    tr = cabbed.truth
    assert np.allclose(tr["roll"], frame.truth["roll"])  # one-way coupling: frame unchanged
    late = tr["t"] > 25.0
    ay, phi, psi = tr["ay"][late], tr["roll"][late], tr["cab_roll"][late]
    assert np.mean(ay) > 1.0
    # steady cab roll: the gradient times the frame's lateral specific force at the mount
    force = ay * np.cos(phi) + GRAVITY * np.sin(phi)
    assert np.mean(psi) == pytest.approx(cab.roll_gradient * np.mean(force), rel=0.02)
    # the IMU's gravity term and roll gyro are those of cab + frame roll
    acc = cabbed.imu["acc_y"][late]
    assert np.mean(acc) == pytest.approx(np.mean(ay * np.cos(phi + psi)
                                                 + GRAVITY * np.sin(phi + psi)), rel=0.02)
    rate = np.gradient(tr["roll"] + tr["cab_roll"], tr["t"])
    assert np.allclose(cabbed.imu["gyro_x"][5:-5], rate[5:-5], atol=2e-3)


def test_low_speed_turns_from_rest_to_rest():
    for vehicle in PRESETS.values():
        scenario = low_speed_turns(3.0, 10.0, turns=1)
        tr = simulate(scenario, vehicle, sensors=IDEAL).truth
        assert tr["speed"][0] == 0.0 and tr["speed"][-1] == 0.0
        assert max(tr["speed"]) == pytest.approx(3.0)
        # one 90 deg left turn (open loop on the linear gain: within 5 deg)
        assert math.degrees(tr["heading"][-1]) == pytest.approx(90.0, abs=5.0)
        turning = tr["yaw_rate"] > 0.8 * 3.0 / 10.0
        radius = tr["speed"][turning] / tr["yaw_rate"][turning]
        assert 8.0 < np.median(radius) < 12.0
        beta = math.degrees(np.max(np.abs(tr["beta"][tr["speed"] > 1.0])))
        assert 6.0 < beta < 12.0  # kinematic side slip atan(l_r / R)
    with pytest.raises(ValueError, match="radius"):
        low_speed_turns(3.0, 1.0)


def test_off_nominal_changes_one_parameter_group():
    h = off_nominal(LOADED, "roll_moment_arm", 1.3)
    assert h.roll_moment_arm == pytest.approx(1.3 * LOADED.roll_moment_arm)
    body = LOADED.roll_inertia - LOADED.sprung_mass * LOADED.roll_moment_arm ** 2
    assert h.roll_inertia - h.sprung_mass * h.roll_moment_arm ** 2 == pytest.approx(body)
    m = off_nominal(LOADED, "sprung_mass", 0.8)
    assert (m.mass, m.sprung_mass) == pytest.approx((0.8 * LOADED.mass, 0.8 * LOADED.sprung_mass))
    k = off_nominal(LOADED, "cornering_stiffness", 0.7)
    assert k.rear_cornering_stiffness == pytest.approx(0.7 * LOADED.rear_cornering_stiffness)
    assert k.roll_stiffness == LOADED.roll_stiffness
    with pytest.raises(ValueError, match="unknown"):
        off_nominal(LOADED, "mu", 0.5)
    cases = list(family(LOADED))
    assert len(cases) == len(PARAMETER_CASES) + 2 * len(CAB_CASES) + len(LOW_SPEED_SCENARIOS)
    assert all(c.since == 30.0 for c in cases if c.group == "parameter")


def test_standstill_offset_and_calibrated_kinematic_roll():
    sensors = SensorConfig(acc_y_bias=0.3, acc_bias_walk=0.0)
    rest = simulate(standstill(duration=3.0), LOADED, sensors=sensors)
    assert standstill_offset(rest) == pytest.approx(0.3, abs=0.01)
    assert standstill_offset(simulate("straight", LOADED, sensors=sensors)) is None
    run = simulate(LOW_SPEED_SCENARIOS[1], LOADED, sensors=sensors)
    roll = calibrated_kinematic_roll(run)
    truth = np.interp(run.imu["t"], run.truth["t"], run.truth["roll"])
    err = math.degrees(np.sqrt(np.mean((roll - truth) ** 2)))
    assert err < 0.3  # low speed, calibrated: the sensor alone is good


def test_case_accuracy_on_a_correctly_configured_plant():
    case = MismatchCase("parameter", "nominal", LOADED, LOW_SPEED_SCENARIOS[2])
    out = case_accuracy(case, LOADED, prediction_config=ESTIMATE_ONLY)
    assert out["filter"] == pytest.approx(out["correct"])
    assert out["filter"] < 0.3
