"""Replay: node path (real node, DDS, sim time) against the fast path, CLI behaviour."""

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from plant_runs import simulation  # noqa: E402

from roll_predictor import cli  # noqa: E402
from roll_predictor.bag import csvout, io  # noqa: E402
from roll_predictor.bag.fast import run_fast  # noqa: E402
from roll_predictor.bag.plan import MissingInputError, load_parameters, make_plan  # noqa: E402
from roll_predictor.bag.replay import run_node  # noqa: E402
from roll_predictor.model.vehicle import PRESETS  # noqa: E402

HEADER = ("t,beta,yaw_rate,roll_rate,roll,ay,ltr,ltr_peak_predicted,time_to_rollover,"
          "warning_level")
DURATION = 6.0  # s of the lane change: through the first steer peak and back


def _truncate(group, t_end):
    keep = group["t"] <= t_end
    return {k: v[keep] for k, v in group.items()}


@pytest.fixture(scope="module")
def sim():
    full = simulation("lane_change_80", "paper_loaded")
    return dataclasses.replace(full, **{g: _truncate(getattr(full, g), DURATION) for g in
                                        ("truth", "imu", "steering", "speed_sensor")})


@pytest.fixture(scope="module")
def bag(sim, tmp_path_factory):
    return io.write_simulation(sim, tmp_path_factory.mktemp("bags") / "lc", "sqlite3")


@pytest.fixture(scope="module")
def node_rows(bag):
    return run_node(make_plan(bag, load_parameters()))[0]


def _csv(tmp_path, name, rows):
    return csvout.write_rows(tmp_path / name, rows).read_bytes()


def test_node_path_equals_fast_path(bag, node_rows, tmp_path):
    fast_rows, _ = run_fast(make_plan(bag, load_parameters()))
    n_imu = io.bag_info(bag).counts[io.IMU_TOPIC]
    assert len(node_rows) == len(fast_rows) == n_imu  # one row per step, inactive included
    table = np.array(node_rows)
    active = table[:, csvout.COLUMNS.index("active")] == 1.0
    assert 0.9 < active.mean() < 1.0 and np.all(np.isnan(table[~active, 1]))
    assert np.nanmax(np.abs(table[:, csvout.COLUMNS.index("ltr")])) > 0.3  # a real manoeuvre
    assert _csv(tmp_path, "node.csv", node_rows) == _csv(tmp_path, "fast.csv", fast_rows)


def test_rows_table_is_what_the_csv_reads_back(node_rows, tmp_path):
    rows = node_rows + [node_rows[-1][:8] + (math.inf,) + node_rows[-1][9:]]  # TTR inf: empty
    back = csvout.read_rows(csvout.write_rows(tmp_path / "t.csv", rows))
    table = csvout.rows_table(rows)
    assert list(table) == list(back)
    for name in back:
        np.testing.assert_array_equal(table[name], back[name], err_msg=name)


def test_csv_roll_moment_arm_columns(node_rows):
    assert csvout.COLUMNS[:10] == tuple(HEADER.split(","))
    assert csvout.COLUMNS[-4:] == ("roll_moment_arm", "roll_moment_arm_std", "roll_gravity",
                                   "bank")
    table = np.array(node_rows)
    arm = table[:, csvout.COLUMNS.index("roll_moment_arm")]
    # learning is on by default; the bag's truck is the configured one, so the configured h_s
    # is kept throughout, with the learner's uncertainty about it
    assert np.all(arm == PRESETS["paper_loaded"].roll_moment_arm)
    assert np.all(table[:, csvout.COLUMNS.index("roll_moment_arm_std")] > 0.0)


def test_csv_roll_gravity_is_body_roll_plus_bank(node_rows):
    rows = csvout.rows_table(node_rows)
    active = rows["active"] == 1
    assert active.mean() > 0.8
    np.testing.assert_allclose(rows["roll_gravity"][active],
                               rows["roll"][active] + rows["bank"][active], atol=1e-15)
    assert np.isnan(rows["roll_gravity"][~active]).all() and np.isnan(rows["bank"][~active]).all()
    assert np.ptp(rows["bank"][active]) > 0.0  # the filter's bank state, not a constant


def test_node_path_equals_fast_path_with_load_estimation(bag, tmp_path):
    # significance 0: every learned change is fed back (the bag's truck is the configured one,
    # so the default test would keep the configured vehicle throughout)
    plan = make_plan(bag, load_parameters() | {"load_estimation.enabled": True,
                                               "load_estimation.significance": 0.0,
                                               "vehicle_preset": "paper_unloaded"})
    node, _ = run_node(plan, out_bag=str(tmp_path / "outputs"))
    fast, _ = run_fast(plan)
    assert len(node) == len(fast) == io.bag_info(bag).counts[io.IMU_TOPIC]
    assert _csv(tmp_path, "n.csv", node) == _csv(tmp_path, "f.csv", fast)
    rows = csvout.read_rows(tmp_path / "n.csv")
    assert np.all(np.isfinite(rows["roll_moment_arm"]))
    assert np.all(rows["roll_moment_arm_std"] > 0.0)
    assert np.ptp(rows["roll_moment_arm"]) > 0.0  # learned from the configured (unloaded) h_s
    assert io.bag_info(tmp_path / "outputs").counts["/roll_predictor/roll_moment_arm"] == len(node)


def test_node_path_equals_fast_path_with_input_delays(bag, node_rows, tmp_path):
    plan = make_plan(bag, load_parameters() | {"steering.delay": 0.05, "speed.delay": 0.08})
    node, _ = run_node(plan)
    fast, _ = run_fast(plan)
    assert _csv(tmp_path, "n.csv", node) == _csv(tmp_path, "f.csv", fast)
    # the last 0.08 s of IMU samples stay in the delay line; the rest are the same steps
    assert len(node_rows) - 10 <= len(node) < len(node_rows)
    assert [row[0] for row in node] == [row[0] for row in node_rows[:len(node)]]


def test_two_node_runs_identical(bag, node_rows, tmp_path):
    again, _ = run_node(make_plan(bag, load_parameters()))
    assert _csv(tmp_path, "a.csv", node_rows) == _csv(tmp_path, "b.csv", again)


def test_cli_replay_csv_header_and_output_bag(bag, node_rows, tmp_path, capsys):
    out_csv, out_bag = tmp_path / "out.csv", tmp_path / "outputs"
    assert cli.main(["replay", str(bag), "--csv", str(out_csv), "--bag", str(out_bag)]) == 0
    text = out_csv.read_text()
    assert text.splitlines()[0].startswith(HEADER + ",")
    assert text == _csv(tmp_path, "ref.csv", node_rows).decode()
    rows = csvout.read_rows(out_csv)
    assert set(np.unique(rows["warning_level"])) <= {0.0, 1.0, 2.0, 3.0}
    assert np.all((rows["warning_level"] == 3.0) == (rows["active"] == 0.0))  # 3: blind
    assert np.all(np.isnan(rows["time_to_rollover"]) | (rows["time_to_rollover"] >= 0))
    info = io.bag_info(out_bag)
    n, n_active = len(node_rows), int(np.sum(rows["active"] == 1.0))
    assert info.counts["/roll_predictor/prediction"] == info.counts[
        "/roll_predictor/warning_level"] == n
    assert info.counts["/roll_predictor/state"] == n_active
    assert info.counts["/roll_predictor/lateral_acceleration"] == n_active
    assert info.counts.get("/diagnostics", 0) >= 4  # 1 s period of sim time
    assert info.topics["/roll_predictor/state"] == "nav_msgs/msg/Odometry"
    assert "ignored topics: /truth/state" in capsys.readouterr().out


def test_cli_fast_replay_same_csv(bag, node_rows, tmp_path):
    out_csv = tmp_path / "fast.csv"
    assert cli.main(["replay", str(bag), "--csv", str(out_csv), "--fast"]) == 0
    assert out_csv.read_bytes() == _csv(tmp_path, "ref.csv", node_rows)


def _copy(src, dst, rename=None, drop=(), extra=False):
    """Copy a bag, renaming or dropping topics, optionally adding an unknown topic."""
    store = io.typestore()
    with io.BagWriter(dst, "mcap") as out:
        for topic, msgtype, ns, raw in io.read_messages(src):
            if topic not in drop:
                out.write((rename or {}).get(topic, topic), msgtype, ns, raw)
            if extra and topic == io.SPEED_TOPIC:
                out.write_message("/chatter", ns, store.types["std_msgs/msg/String"](data="hi"))
    return dst


def test_missing_input_named_non_zero_exit(bag, tmp_path, capsys):
    broken = _copy(bag, tmp_path / "nospeed", drop={io.SPEED_TOPIC})
    status = cli.main(["replay", str(broken), "--csv", str(tmp_path / "x.csv")])
    assert status != 0
    err = capsys.readouterr().err
    assert "/vehicle/speed" in err and "std_msgs/msg/Float64" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()
    with pytest.raises(MissingInputError, match="sensor_msgs/msg/JointState"):
        make_plan(bag, load_parameters() | {"steering.type": "joint_state"})


def test_remap_and_unknown_topics(bag, node_rows, tmp_path):
    moved = _copy(bag, tmp_path / "moved", rename={io.IMU_TOPIC: "/sensors/imu"}, extra=True)
    with pytest.raises(MissingInputError, match="/imu/data"):
        make_plan(moved, load_parameters())
    plan = make_plan(moved, load_parameters(), ["sensors/imu:=/imu/data"])
    assert plan.sources["/sensors/imu"] == "imu"
    assert plan.ignored == ("/chatter", io.TRUTH_TOPIC)
    rows, _ = run_node(plan)
    assert _csv(tmp_path, "moved.csv", rows) == _csv(tmp_path, "ref.csv", node_rows)
    with pytest.raises(ValueError, match="FROM:=TO"):
        make_plan(moved, load_parameters(), ["/sensors/imu"])


def test_params_applied_in_order(bag, node_rows, tmp_path):
    first, second = tmp_path / "a.yaml", tmp_path / "b.yaml"
    first.write_text("/**:\n  ros__parameters:\n    prediction:\n      horizon: 2.0\n"
                     "    warning:\n      caution_time: 1.5\n")
    second.write_text("roll_predictor:\n  ros__parameters:\n    prediction:\n"
                      "      horizon: 1.0\n")
    flat = load_parameters([first, second])
    assert flat["prediction.horizon"] == 1.0 and flat["warning.caution_time"] == 1.5
    plan = make_plan(bag, flat)
    node, _ = run_node(plan)
    fast, _ = run_fast(plan)
    assert _csv(tmp_path, "n.csv", node) == _csv(tmp_path, "f.csv", fast)
    assert _csv(tmp_path, "n.csv", node) != _csv(tmp_path, "ref.csv", node_rows)
    t_peak = np.array(node)[:, csvout.COLUMNS.index("t_peak")]
    assert np.nanmax(t_peak) <= 1.0 + 1e-9 < np.nanmax(np.array(node_rows)[:, 10])
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    prediction:\n      horizn: 1.0\n")
    with pytest.raises(ValueError, match="prediction.horizn"):
        load_parameters([bad])


ROS_MODULES = ("rclpy", "std_msgs", "nav_msgs", "geometry_msgs", "sensor_msgs",
               "builtin_interfaces", "diagnostic_msgs", "roll_predictor.ros")


def test_fast_path_and_identify_import_no_ros(bag):
    """``--fast``, ``evaluate --fast`` and ``identify`` run without the ROS message packages."""
    import subprocess
    import sys
    code = ("import sys\n"
            "from roll_predictor import cli, identify\n"
            "from roll_predictor.bag import evaluate\n"
            "from roll_predictor.bag.fast import run_fast\n"
            "from roll_predictor.bag.plan import load_parameters, make_plan\n"
            f"rows, _ = run_fast(make_plan({str(bag)!r}, load_parameters()))\n"
            "assert rows\n"
            f"print(sorted(m for m in sys.modules if m.startswith({ROS_MODULES!r})))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]", out
