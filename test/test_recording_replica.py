"""The replica of a tractor's first recording, and the estimator on it (typical parameters).

Terrain with grade and bank, hand-wheel lash, CAN delays, an air-suspended cab, a tilted IMU
and three tight turns from rest (:mod:`roll_predictor.plant.replica`), configured with
``config/class8_tractor.yaml`` as a user would; the delay line and the IMU-pitch correction
on their own.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from roll_predictor import cli
from roll_predictor.estimation.imu_pitch import ImuPitch, corrected_roll_rate
from roll_predictor.estimation.input_delay import DelayLine
from roll_predictor.estimation.measurement import MIN_FRAME_SHARE, ImuMounting, Mounting
from roll_predictor.model.vehicle import GRAVITY, load_yaml
from roll_predictor.model.yaw_roll import steady_roll_gradient, steady_state
from roll_predictor.offline import events, feed
from roll_predictor.params import configs_from_parameters, flat_parameters_from_yaml
from roll_predictor.plant.accuracy import recording_accuracy
from roll_predictor.plant.replica import (
    CAB,
    TRUTH,
    TYPICAL,
    RecordingSensors,
    Terrain,
    _add_bank,
    scenario,
    simulate_recording,
)
from roll_predictor.plant.simulate import simulate, write_csv

CONFIG = Path(__file__).resolve().parents[1] / "config" / "class8_tractor.yaml"


@pytest.fixture(scope="module")
def replica():
    return simulate_recording(seed=1)


def test_a_cab_adds_its_roll_to_the_bodys_and_the_frame_is_recovered():
    """The roll model of an IMU on a cab: G_b = G_f + G_c (1 + g G_f), and back."""
    cab = math.radians(1.0)
    mounting = ImuMounting(lever_arm=1.4, cab_roll_gradient=cab)
    body = mounting.roll_model(TYPICAL)
    frame = steady_roll_gradient(TYPICAL)
    assert steady_roll_gradient(body) == pytest.approx(frame + cab * (1.0 + GRAVITY * frame))
    assert steady_state(body, 4.0).roll_gradient == pytest.approx(
        steady_roll_gradient(body), rel=0.02)  # what the 3-DOF model turns at yard speed
    # the roll mode keeps its damping ratio; nothing else changes
    ratio = [v.roll_damping / math.sqrt(v.roll_stiffness - v.sprung_mass * GRAVITY
                                        * v.roll_moment_arm) for v in (TYPICAL, body)]
    assert ratio[1] == pytest.approx(ratio[0])
    changed = {k for k, v in body.to_dict().items() if v != getattr(TYPICAL, k)}
    assert changed == {"roll_stiffness", "roll_damping"}
    for v in (TYPICAL, TRUTH):
        back = mounting.frame_model(mounting.roll_model(v))
        for k, value in v.to_dict().items():
            assert getattr(back, k) == pytest.approx(value, rel=1e-12), k
    # a body that rolls less than the cab alone: the frame keeps a share, it does not flip
    stiff = mounting.frame_model(TRUTH.with_values(roll_stiffness=5.0e6))
    assert steady_roll_gradient(stiff) == pytest.approx(
        MIN_FRAME_SHARE * steady_roll_gradient(TRUTH.with_values(roll_stiffness=5.0e6)))
    # no cab, a chassis or a gravity-compensated IMU: the vehicle as configured
    assert ImuMounting(lever_arm=1.4).roll_model(TYPICAL) is TYPICAL
    for kind in (Mounting.CHASSIS, Mounting.GRAVITY_COMPENSATED):
        assert ImuMounting(kind=kind, cab_roll_gradient=cab).roll_model(TYPICAL) is TYPICAL


def test_the_users_yaml_is_the_typical_truck_and_not_the_truth():
    assert load_yaml(CONFIG) == TYPICAL
    differs = [k for k, v in TYPICAL.to_dict().items() if v != getattr(TRUTH, k)]
    assert {"mass", "roll_moment_arm", "roll_stiffness",
            "front_cornering_stiffness"} <= set(differs)
    assert 10000.0 <= TYPICAL.mass <= 12000.0 and 10000.0 <= TRUTH.mass <= 12000.0


def test_replica_has_the_recordings_properties(replica):
    tr, sensors = replica.truth, RecordingSensors()
    moving = tr["speed"] > 0.2
    assert 3.0 <= tr["speed"].max() <= 6.0
    assert 2.0 <= np.abs(tr["ay"]).max() <= 2.6  # peak |a_y| about 2.2 m/s^2
    assert math.degrees(np.abs(tr["steer"]).max()) > 25.0  # tan(delta) != delta
    assert 230.0 <= math.degrees(tr["heading"][-1]) <= 290.0  # three 90 deg left turns
    # the ground is hardly ever level; grade and bank change by a degree or more within 50 m
    tilt = np.degrees(np.hypot(tr["bank"], tr["grade"]))
    assert np.mean(tilt[moving] > 0.5) > 0.9 and tilt[0] > 0.5
    for name in ("grade", "bank"):
        s, x = tr["distance"], np.degrees(tr[name])
        changes = [np.ptp(x[(s >= a) & (s < a + 50.0)]) for a in np.arange(0.0, s[-1] - 50, 10)]
        assert max(changes) >= 1.0, name
    # the roll gyro sees yaw x grade: r tan(gamma) beyond the roll relative to gravity
    chi_rate = np.gradient(tr["roll_gravity"], tr["t"])
    coupling = tr["yaw_rate"] * np.tan(tr["grade"] + sensors.mount_pitch)
    gyro_x = replica.imu["gyro_x"] - replica.biases["gyro_x"]
    turning = np.abs(tr["yaw_rate"]) > 0.2
    slope = np.polyfit(coupling[turning], (gyro_x - chi_rate)[turning], 1)[0]
    assert slope == pytest.approx(1.0, abs=0.1)
    assert np.abs(coupling).max() > math.radians(0.5)  # deg/s of false roll rate
    # CAN delays and the hand wheel with its lash
    assert replica.steering["t"][0] == pytest.approx(sensors.steering_delay + 0.004)
    assert replica.speed_sensor["t"][0] == pytest.approx(sensors.speed_delay + 0.008)
    wheel = np.interp(tr["t"], replica.steering["t"] - sensors.steering_delay,
                      replica.steering["angle"]) / sensors.steering_ratio
    straight = moving & (np.abs(tr["steer"]) < math.radians(1.0))
    play = np.degrees(np.abs(wheel - tr["steer"])[straight])
    assert 0.3 < play.max() < 0.8  # about +-0.5 deg at the road wheel
    assert replica.cab is not None and np.abs(tr["cab_roll"]).max() > math.radians(1.0)


def test_delay_line_releases_in_the_order_of_the_moments():
    line = DelayLine({"steering": 0.15, "speed": 0.2})
    line.push("steering", 1.00, "s1")  # describes 0.85
    line.push("speed", 1.00, "v1")  # describes 0.80
    line.push("imu", 0.90, "i0")
    assert list(line.release()) == []  # nothing complete before 0.90 - 0.2
    line.push("imu", 1.01, "i1")  # complete up to 0.81: the speed of 0.80 only
    assert list(line.release()) == [("speed", pytest.approx(0.80), "v1")]
    line.push("imu", 1.10, "i2")  # complete up to 0.90: steering 0.85, then the IMU at 0.90
    assert list(line.release()) == [("steering", pytest.approx(0.85), "s1"), ("imu", 0.90, "i0")]
    assert len(line) == 2 and line.latency == 0.2


def test_configured_delays_give_the_estimate_of_undelayed_inputs(replica):
    """The core with the true delays on late-stamped inputs = no delays on on-time ones."""
    sensors = RecordingSensors()
    flat = flat_parameters_from_yaml([CONFIG]) | {"load_estimation.enabled": False}
    delayed = configs_from_parameters(flat | {"steering.delay": sensors.steering_delay,
                                              "speed.delay": sensors.speed_delay}).pipeline()
    on_time = configs_from_parameters(flat | {"steering.delay": 0.0,
                                              "speed.delay": 0.0}).pipeline()
    shifted = type("Shifted", (), {})()
    shifted.imu = replica.imu
    shifted.steering = {"t": replica.steering["t"] - sensors.steering_delay,
                        "angle": replica.steering["angle"]}
    shifted.speed_sensor = {"t": replica.speed_sensor["t"] - sensors.speed_delay,
                            "speed": replica.speed_sensor["speed"]}
    late = [s for t, n, v in events(replica) if (s := feed(delayed, t, n, v)) is not None]
    now = {s.t: s for t, n, v in events(shifted) if (s := feed(on_time, t, n, v)) is not None}
    assert len(late) > 0.99 * len(now) - 25  # the last 0.21 s stay in the delay line
    active = [s for s in late if s.active]
    assert len(active) > 0.8 * len(late)
    for s in active[::50]:
        np.testing.assert_allclose(s.state, now[s.t].state, rtol=1e-9, atol=1e-12)


def test_pitch_from_longitudinal_force_and_the_roll_gyro_correction():
    pitch, dt = ImuPitch(), 0.01
    grade, accel = math.radians(2.0), 0.5  # accelerating up a 2 deg grade
    for k in range(500):
        speed = 2.0 + accel * k * dt
        pitch.update(dt, accel + GRAVITY * math.sin(grade), speed, 0.0, (0.0, 0.0))
    assert pitch.pitch == pytest.approx(grade, abs=math.radians(0.05))
    assert corrected_roll_rate(0.3 * math.tan(grade), 0.3, grade) == pytest.approx(0.0)
    # a turn on an uncertain side slip holds the pitch instead of following r v_y's error
    held = pitch.pitch
    for _ in range(100):
        pitch.update(dt, accel + GRAVITY * math.sin(grade) + 0.5, speed, 0.4, (0.0, 2.0))
    assert abs(pitch.pitch - held) < math.radians(0.1)


def test_estimate_on_the_replica_holds_against_the_ins(replica):
    """Typical parameters, cold start: gravity-referenced roll against the INS in the cab."""
    configs = configs_from_parameters(flat_parameters_from_yaml([CONFIG]))
    r = recording_accuracy(replica, configs)
    assert r["active_moving"] > 0.99
    assert r["gravity"] <= 0.4 and r["gravity"] < r["calibrated_kinematic"]
    assert r["body"] <= 0.3 and r["bank"] <= 0.3
    # without the cab in the roll model the body rolls 4x the frame's configured gradient:
    # the roll gyro's excess at the first turn's entry goes into the bank rate
    rigid = configs_from_parameters(flat_parameters_from_yaml([CONFIG])
                                    | {"imu.cab_roll_gradient": 0.0})
    assert recording_accuracy(replica, rigid)["body"] > 1.5 * r["body"]
    # without the pitch compensation the grade and the mount's tilt cost a degree
    off = configs_from_parameters(flat_parameters_from_yaml([CONFIG])
                                  | {"imu.pitch_compensation": False})
    assert recording_accuracy(replica, off)["gravity"] > 2.0 * r["gravity"]


def test_the_load_transfer_of_a_cab_imu_is_the_frames(replica):
    # the filter's roll is the cab's (frame plus cab, about three times the frame's here): the
    # load transfer and the horizon take the frame's share of it, as on a truck without a cab
    from roll_predictor.offline import collect

    configs = configs_from_parameters(flat_parameters_from_yaml([CONFIG]))
    pipeline = configs.pipeline()
    run = collect([step for t, name, value in events(replica)
                   if (step := feed(pipeline, t, name, value)) is not None])
    ltr = np.asarray(run["ltr"], dtype=float)
    truth = np.interp(run["t"], replica.truth["t"], replica.truth["ltr"])
    peak, true_peak = np.nanmax(np.abs(ltr)), np.max(np.abs(truth))
    assert 0.5 * true_peak < peak < 1.1 * true_peak  # the cab's roll as the frame's: 1.6x
    assert 0.1 < pipeline.estimator.frame_share < 0.5  # the truck's own: 0.45 / 1.42


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_identify_on_the_replica_says_which_driving_is_missing(seed, replica, tmp_path, capsys):
    # three yard turns on ground whose bank changes by 1-2 deg between them: not within
    # +-25 %, and the message says so and what driving would be (every seed of the family)
    write_csv(replica if seed == 1 else simulate_recording(seed=seed), tmp_path / "replica")
    status = cli.main(["identify", str(tmp_path / "replica"), "--vehicle", str(CONFIG),
                       "--params", str(CONFIG)])
    assert status == cli.EXIT_NOT_IDENTIFIED
    err = capsys.readouterr().err
    assert "nothing written" in err
    assert "at >= 8 m/s" in err and "kinematic single track" in err  # why not at yard speed
    assert "roll gradient" in err and "circles in both directions" in err  # what driving would
    assert "more turns like these" in err


def test_a_bank_on_the_sensors_is_the_bank_in_the_dynamics():
    """A bank on the IMU and the truth, with the body's lean, is one in the dynamics.

    The CommonRoad model has no bank: the replica puts it on the IMU and the truth, with the
    body's quasi-static lean. On our plant that matches the bank in the dynamics.
    """
    sensors, terrain = RecordingSensors(), Terrain(seed=0)
    runs = {}
    for banked in (True, False):
        sc, _ = scenario(terrain, sensors, 0, banked=banked)
        runs[banked] = simulate(sc, TRUTH, seed=0, sensors=sensors.sensors, cab=CAB)
        runs[banked].truth["body_roll"] = runs[banked].truth["roll"] + runs[banked].truth[
            "cab_roll"]
    dynamic, level = runs[True], runs[False]
    _, bank_fn = terrain.profiles()
    bank = np.array([bank_fn(s) for s in level.truth["distance"]])
    assert np.abs(level.truth["bank"]).max() == 0.0 and np.degrees(bank[:, 0]).max() > 1.5
    unleaned = level.truth["body_roll"].copy()
    _add_bank(level.imu, level.truth, bank[:, 0], bank[:, 1] * level.truth["speed"],
              steady_roll_gradient(TRUTH), CAB.roll_gradient)
    rms = {k: float(np.sqrt(np.mean((dynamic.imu[k] - level.imu[k]) ** 2)))
           for k in ("acc_y", "acc_z", "gyro_x")}
    assert rms["acc_y"] < 0.015 and rms["acc_z"] < 0.003 and rms["gyro_x"] < 0.001
    body = dynamic.truth["body_roll"] - level.truth["body_roll"]
    assert math.degrees(float(np.sqrt(np.mean(body ** 2)))) < 0.03
    lean = level.truth["body_roll"] - unleaned
    assert math.degrees(float(np.sqrt(np.mean(lean ** 2)))) > 0.2  # the lean is not negligible
