"""The node's start-up and identity.

Bad params files and unknown parameter names give one clear line and exit status 1;
/diagnostics names every status after the fully qualified node name.

In-process, fresh rclpy Context per test (``ros_context``); ``main()`` is called only with
command lines that fail before ``rclpy.init`` succeeds or right after it.
"""

import time

import pytest

pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from roll_predictor.ros import startup  # noqa: E402
from roll_predictor.ros.node import RollPredictorNode, main  # noqa: E402

TIMEOUT = 20.0
QOS = QoSProfile(depth=100)


def _fatal_lines(capfd):
    """Return the FATAL lines the node logged on stderr, and the whole stderr."""
    err = capfd.readouterr().err
    return [line for line in err.splitlines() if "[FATAL]" in line], err


@pytest.fixture
def params_context(tmp_path):
    """``make(yaml_text)``: a fresh Context initialised with ``--params-file`` of that text."""
    made = []

    def make(text):
        path = tmp_path / f"params{len(made)}.yaml"
        path.write_text(text)
        ctx = Context()
        made.append(ctx)
        import rclpy
        rclpy.init(args=["--ros-args", "--params-file", str(path)], context=ctx)
        return ctx
    yield make
    for ctx in made:
        ctx.try_shutdown()


# ------------------------------------------------------------------ unknown parameter names
def test_unknown_parameter_override_fails_naming_it_with_a_suggestion(ros_context):
    with pytest.raises(ValueError, match=r"vehicle\.masss \(did you mean vehicle\.mass\?\)"):
        RollPredictorNode(context=ros_context,
                          parameter_overrides=[Parameter("vehicle.masss", value=7000.0)])


def test_unknown_parameter_in_a_params_file_fails(params_context):
    ctx = params_context("/**:\n  ros__parameters:\n    filter:\n      min_sped: 2.0\n"
                         "    vehicle_presett: paper_unloaded\n")
    with pytest.raises(ValueError) as info:
        RollPredictorNode(context=ctx)
    text = str(info.value)
    assert "filter.min_sped (did you mean filter.min_speed?)" in text
    assert "vehicle_presett (did you mean vehicle_preset?)" in text


def test_a_retired_learner_setting_in_a_params_file_fails_naming_it(params_context):
    ctx = params_context("/**:\n  ros__parameters:\n    load_estimation:\n"
                         "      model: configured\n")
    with pytest.raises(ValueError, match=r"load_estimation\.model \(removed: the roll-gradient "
                                         r"learner is the only one; delete it\)"):
        RollPredictorNode(context=ctx)


def test_other_nodes_parameters_in_a_shared_file_only_warn(params_context, capfd):
    ctx = params_context("/**:\n  ros__parameters:\n    use_sim_time: false\n"
                         "    camera_exposure: 0.01\n"
                         "other_node:\n  ros__parameters:\n    vehicle.masss: 1.0\n"
                         "roll_predictor:\n  ros__parameters:\n    vehicle.mass: 8000.0\n")
    node = RollPredictorNode(context=ctx)
    try:
        assert node.pipeline.vehicle.mass == 8000.0
    finally:
        node.destroy_node()
    err = capfd.readouterr().err
    warning = [line for line in err.splitlines() if "[WARN]" in line]
    assert len(warning) == 1 and "camera_exposure" in warning[0], err
    assert "use_sim_time" not in warning[0] and "masss" not in err  # other_node's: not ours


def test_main_exits_1_with_one_line_for_an_unknown_parameter(tmp_path, capfd):
    path = tmp_path / "typo.yaml"
    path.write_text("/**:\n  ros__parameters:\n    vehicle:\n      masss: 7000.0\n")
    assert main(["roll_predictor_node", "--ros-args", "--params-file", str(path)]) == 1
    fatal, err = _fatal_lines(capfd)
    assert len(fatal) == 1 and "vehicle.masss (did you mean vehicle.mass?)" in fatal[0], err
    assert "Traceback" not in err


# ------------------------------------------------------------------ unreadable params files
@pytest.mark.parametrize("content, expected", [
    (None, "cannot read it (No such file or directory)"),
    ("/**:\n  ros__parameters:\n    vehicle: {mass: [1, 2\n", "YAML syntax error at line 4"),
    ("/**:\n  ros__parameters:\n   vehicle.mass: 1\n  bad: [\n", "YAML syntax error at line"),
    ("/**:\n\tros__parameters: {}\n", "YAML syntax error at line 2, column 1"),
])
def test_main_exits_1_with_one_line_for_a_bad_params_file(tmp_path, capfd, content, expected):
    path = tmp_path / "params.yaml"
    if content is not None:
        path.write_text(content)
    assert main(["roll_predictor_node", "--ros-args", "--params-file", str(path)]) == 1
    fatal, err = _fatal_lines(capfd)
    assert err.count("\n") == 1 and len(fatal) == 1, err  # nothing else, rcl's line included
    assert f"params file {path}: {expected}" in fatal[0]


def test_main_exits_1_with_one_line_for_what_rcl_rejects(capfd):
    assert main(["roll_predictor_node", "--ros-args", "--no-such-flag"]) == 1
    fatal, err = _fatal_lines(capfd)
    assert len(fatal) == 1 and "unknown ROS arguments ['--no-such-flag']" in fatal[0], err
    assert main(["roll_predictor_node", "--ros-args", "-p", "vehicle.mass:=[1,"]) == 1
    fatal, err = _fatal_lines(capfd)
    assert len(fatal) == 1 and "vehicle.mass:=[1," in fatal[0], err
    assert "Traceback" not in err and ".c:" not in fatal[0]


def test_params_files_are_taken_from_ros_args_sections_only():
    args = ["node", "--params-file", "not_ros.yaml", "--ros-args", "-p", "a:=1",
            "--params-file", "a.yaml", "--", "--params-file", "app.yaml",
            "--ros-args", "--params-file", "b.yaml"]
    assert startup.params_files(args) == ["a.yaml", "b.yaml"]


# ------------------------------------------------------------------ names on /diagnostics
NODES = (("rp2", ""), ("roll_predictor", "truck1"), ("roll_predictor", "truck2"))


def test_diagnostics_of_three_nodes_are_named_after_each_node(ros_context):
    nodes = [RollPredictorNode(name, namespace=ns, context=ros_context,
                               parameter_overrides=[Parameter("diagnostics_period", value=0.2)])
             for name, ns in NODES]
    io = Node("diagnostics_listener", context=ros_context)
    received = {}
    io.create_subscription(DiagnosticArray, "/diagnostics",
                           lambda msg: received.update({s.name: s for s in msg.status}), QOS)
    # Only truck1 is fed (its relative inputs resolve in its namespace).
    imu = io.create_publisher(Imu, "/truck1/imu/data", QOS)
    steer = io.create_publisher(Float64, "/truck1/vehicle/steering_angle", QOS)
    speed = io.create_publisher(Float64, "/truck1/vehicle/speed", QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in nodes + [io]:
        executor.add_node(n)
    fqns = ("/rp2", "/truck1/roll_predictor", "/truck2/roll_predictor")
    try:
        deadline = time.monotonic() + TIMEOUT
        while not all(f"{f}: filter" in received for f in fqns) or \
                received["/truck1/roll_predictor: imu input"].level != DiagnosticStatus.OK:
            assert time.monotonic() < deadline, sorted(received)
            msg = Imu()
            msg.header.stamp = nodes[1].get_clock().now().to_msg()
            msg.linear_acceleration.z = 9.81
            imu.publish(msg)
            steer.publish(Float64(data=0.0))
            speed.publish(Float64(data=20.0))
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        for n in nodes + [io]:
            n.destroy_node()
    for fqn in fqns:
        mine = {k: s for k, s in received.items() if k.startswith(f"{fqn}: ")}
        assert {k.split(": ", 1)[1] for k in mine} == {
            "imu input", "steering input", "speed input", "filter", "load estimation"}, fqn
        assert {s.hardware_id for s in mine.values()} == {fqn}
    assert len(received) == 15  # no status shared between the nodes
    assert received["/truck2/roll_predictor: imu input"].level == DiagnosticStatus.STALE
    assert received["/rp2: imu input"].level == DiagnosticStatus.STALE
