"""Simulated rosbag2 round trip (sqlite3 and mcap): stamps, receive times, truth, --list."""

import dataclasses

import numpy as np
import pytest
import yaml

from roll_predictor import cli
from roll_predictor.bag import io
from roll_predictor.model.vehicle import PRESETS
from roll_predictor.plant import SCENARIOS, simulate


@pytest.fixture(scope="module")
def sim():
    return simulate("lane_change_80", PRESETS["paper_loaded"], seed=3)


@pytest.mark.parametrize("storage, suffix", [("sqlite3", ".db3"), ("mcap", ".mcap")])
def test_round_trip(sim, tmp_path, storage, suffix):
    path = io.write_simulation(sim, tmp_path / "bag", storage, start_time=500.0)
    assert list(path.glob(f"*{suffix}")), "storage file of the chosen plugin"
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == storage and meta["version"] == io.BAG_VERSION

    info = io.bag_info(path)
    assert info.topics == {io.IMU_TOPIC: io.IMU_TYPE, io.STEERING_TOPIC: io.FLOAT64_TYPE,
                           io.SPEED_TOPIC: io.FLOAT64_TYPE, io.TRUTH_TOPIC: io.ARRAY_TYPE}
    assert info.counts[io.IMU_TOPIC] == len(sim.imu["t"])
    assert info.counts[io.STEERING_TOPIC] == len(sim.steering["t"])
    assert info.counts[io.SPEED_TOPIC] == len(sim.speed_sensor["t"])
    assert info.start == 500 * 10**9

    received = {io.IMU_TOPIC: [], io.STEERING_TOPIC: [], io.SPEED_TOPIC: []}
    stamps, gyro_z, steer = [], [], []
    last = -1
    for topic, _, ns, msg in io.read_messages(path, received, deserialize=True):
        assert ns >= last, "bag order is receive-time order"
        last = ns
        received[topic].append(ns)
        if topic == io.IMU_TOPIC:
            stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            gyro_z.append(msg.angular_velocity.z)
            assert msg.header.frame_id == "imu_link" and msg.orientation_covariance[0] == -1.0
        elif topic == io.STEERING_TOPIC:
            steer.append(msg.data)

    def ns(t):
        return [io.to_ns(x, 500 * 10**9) for x in t]

    assert stamps == received[io.IMU_TOPIC] == ns(sim.imu["t"])  # header stamp = receive time
    assert received[io.STEERING_TOPIC] == ns(sim.steering["t"])  # own rate and offset
    assert received[io.SPEED_TOPIC] == ns(sim.speed_sensor["t"])
    np.testing.assert_array_equal(gyro_z, sim.imu["gyro_z"])
    np.testing.assert_array_equal(steer, sim.steering["angle"])

    truth = io.read_truth(path)
    np.testing.assert_allclose(truth["t"], 500.0 + sim.truth["t"], rtol=0, atol=1e-9)
    for name in ("beta", "yaw_rate", "roll_rate", "roll", "ay", "ltr"):
        np.testing.assert_array_equal(truth[name], sim.truth[name])
    np.testing.assert_array_equal(truth["wheel_lift"] != 0.0, sim.truth["wheel_lift"])
    assert set(io.TRUTH_FIELDS[1:]) <= set(truth)


def test_truth_with_wheel_lift_and_no_truth_topic(tmp_path):
    sim = simulate("fishhook", PRESETS["paper_loaded"], seed=0)
    short = dataclasses.replace(sim, truth={k: v[:50] for k, v in sim.truth.items()})
    truth = io.read_truth(io.write_simulation(sim, tmp_path / "fish"))
    assert truth["wheel_lift"].max() == 1.0 and np.max(np.abs(truth["ltr"])) > 0.9
    assert io.read_truth(tmp_path / "fish", topic="/nothing") is None
    assert len(io.read_truth(io.write_simulation(short, tmp_path / "short"))["t"]) == 50


def test_input_topics_are_the_node_defaults():
    node = pytest.importorskip("roll_predictor.ros.node")
    assert io.IMU_TOPIC == "/" + node.IMU_TOPIC
    assert io.STEERING_TOPIC == "/" + node.STEERING_TOPIC
    assert io.SPEED_TOPIC == "/" + node.SPEED_TOPIC


def test_bad_arguments(sim, tmp_path):
    with pytest.raises(ValueError, match="start_time"):
        io.write_simulation(sim, tmp_path / "a", start_time=0.0)
    io.write_simulation(sim, tmp_path / "b")
    with pytest.raises(ValueError, match="exists"):
        io.write_simulation(sim, tmp_path / "b")
    with pytest.raises(ValueError, match="storage"):
        io.BagWriter(tmp_path / "c", "rosbag1")
    with pytest.raises(ValueError, match="does not exist"):
        io.bag_info(tmp_path / "missing")


def test_cli_list_and_simulate(tmp_path, capsys):
    assert cli.main(["simulate", "--list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == len(SCENARIOS)
    for line, (name, scenario) in zip(lines, SCENARIOS.items()):
        assert line.split()[0] == name and line.endswith(scenario.description)

    out = tmp_path / "lc.db3"
    assert cli.main(["simulate", "lane_change_80", "--preset", "paper_unloaded", "-o", str(out),
                     "--storage", "sqlite3", "--seed", "2"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert io.bag_info(out).counts[io.IMU_TOPIC] > 500

    assert cli.main(["simulate", "lane_change_80"]) == cli.EXIT_USAGE
    assert "-o BAG" in capsys.readouterr().err
    assert cli.main(["simulate", "nonsense", "-o", str(tmp_path / "x")]) == cli.EXIT_USAGE
    assert "nonsense" in capsys.readouterr().err
