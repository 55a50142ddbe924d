"""The colcon-built package under the real ROS 2 command line: launch, run, param.

Needs a ``ros2`` of ROS 2 Jazzy, found in this order: ``$ROS2CLI_ENV`` (the ``env.sh`` that
``../shared/ros2cli/build.sh ROOT`` writes; ``.ci/run`` builds one), ``/tmp/ros2cli/env.sh``,
or ``ros2`` on PATH (a sourced ROS 2 install). Skipped when there is none.

Every command runs in its own process with its own environment: the project venv's library
path and ``_ROS_WHEELS_BOOTSTRAP_COMPLETE`` are removed, then the ``env.sh`` (if any) and the
colcon install's ``local_setup.bash`` are sourced, as a user would in a fresh shell. Background
processes (``ros2 launch``, ``ros2 run``) get their own session and are stopped with SIGINT to
it, as ``ros2 launch`` expects.
"""

import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

from roll_predictor.model.vehicle import PRESETS

REPO = Path(__file__).resolve().parents[1]
DEFAULT_ENV_SH = Path("/tmp/ros2cli/env.sh")
TIMEOUT = 120.0  # s to come up: the node imports numpy/scipy on a shared 2-core machine
CLI = ("--no-daemon", "--spin-time", "3")
LOADED_MASS, UNLOADED_MASS = PRESETS["paper_loaded"].mass, PRESETS["paper_unloaded"].mass
#: ``ros2 run`` command lines that must fail (exit 1) with one line naming the problem.
BAD_RUNS = ((("--params-file", "/nonexistent/params.yaml"), "cannot read it"),
            (("-p", "vehicle.masss:=7000.0"), "vehicle.masss (did you mean vehicle.mass?)"))
NODES = {"default": "/truck1/roll_predictor", "custom": "/truck2/roll_predictor", "run": "/rp2"}

pytestmark = pytest.mark.packaging


def _setup_files() -> list[str] | None:
    """Files to source before ``ros2`` ([] for a ``ros2`` on PATH); None: no ros2 here."""
    given = os.environ.get("ROS2CLI_ENV")
    if given:
        assert Path(given).is_file(), f"ROS2CLI_ENV={given} does not exist"
        return [given]
    if DEFAULT_ENV_SH.is_file():
        return [str(DEFAULT_ENV_SH)]
    return [] if shutil.which("ros2", path=_clean_env()["PATH"]) else None


def _clean_env() -> dict[str, str]:
    """Return this process's environment without the project venv (under ``sys.prefix``)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith("_ROS_WHEELS") and k not in ("VIRTUAL_ENV", "PYTHONHOME")}
    for key in ("PATH", "LD_LIBRARY_PATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH",
                "PYTHONPATH"):
        kept = [p for p in env.get(key, "").split(os.pathsep)
                if p and not Path(p).resolve().is_relative_to(Path(sys.prefix).resolve())]
        if kept:
            env[key] = os.pathsep.join(kept)
        else:
            env.pop(key, None)
    env.setdefault("PATH", "/usr/local/bin:/usr/bin:/bin")
    return env


@pytest.fixture(scope="module")
def ros2(install_dir, tmp_path_factory):
    """``ros2(*args)`` → the argv that runs ``ros2 args...`` in a fresh ROS shell; and its env."""
    files = _setup_files()
    if files is None:
        pytest.skip("no ros2 CLI (set ROS2CLI_ENV to an env.sh of ../shared/ros2cli/build.sh)")
    script = "".join(f"source {shlex.quote(f)}\n" for f in files)
    script += f"source {shlex.quote(str(install_dir / 'local_setup.bash'))}\nexec \"$@\"\n"
    env = _clean_env()
    env["ROS_HOME"] = str(tmp_path_factory.mktemp("ros_home"))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

    def argv(*args: str) -> list[str]:
        return ["bash", "-c", script, "bash", "ros2", *args]
    argv.env = env
    return argv


def _run(ros2, *args, timeout=60.0):
    return subprocess.run(ros2(*args), env=ros2.env, capture_output=True, text=True,
                          timeout=timeout)


class Background:
    """A ``ros2 launch`` or ``ros2 run`` in its own session, output in a log file."""

    def __init__(self, ros2, log: Path, *args: str) -> None:
        self.log = log
        with open(log, "w") as fh:
            self.proc = subprocess.Popen(ros2(*args), env=ros2.env, stdout=fh,
                                         stderr=subprocess.STDOUT, start_new_session=True)

    def output(self) -> str:
        return self.log.read_text()

    def stop(self) -> int:
        """SIGINT to the session (what Ctrl-C does); its exit status."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        return self.proc.returncode


def _wait_up(ros2, proc, node):
    """``ros2 param get node vehicle_preset`` until the node answers; its output."""
    deadline = time.monotonic() + TIMEOUT
    while True:
        assert proc.proc.poll() is None, f"{node} exited:\n{proc.output()}"
        got = _run(ros2, "param", "get", *CLI, node, "vehicle_preset")
        if got.returncode == 0:
            return got.stdout.strip()
        assert time.monotonic() < deadline, f"{node} not up:\n{got.stderr}\n{proc.output()}"
        time.sleep(1.0)


def _param_set_then_get(ros2, node, name, value):
    """``ros2 param set`` then ``ros2 param get`` of the same parameter; both results."""
    return (_run(ros2, "param", "set", *CLI, node, name, value),
            _run(ros2, "param", "get", *CLI, node, name))


def _parameters(dump: str, node: str) -> dict:
    """``ros2 param dump`` output → ``{name: value}`` (dotted names)."""
    from roll_predictor.params import flatten

    return flatten(yaml.safe_load(dump)[node]["ros__parameters"])


@pytest.fixture(scope="module")
def graph(ros2, tmp_path_factory):
    """Three nodes started at once (two ``ros2 launch``, one ``ros2 run``), then queried.

    Also the :data:`BAD_RUNS`, in parallel.

    Yields ``(processes, results)``: ``results`` holds what the ros2 commands printed, run
    in parallel once every node answers (each command spins 3 s for discovery).
    """
    tmp = tmp_path_factory.mktemp("graph")
    truck = tmp / "my_truck.yaml"
    truck.write_text((REPO / "config" / "paper_unloaded.yaml").read_text()
                     .replace("mass: 4665.0", "mass: 5000.0", 1))
    procs = {
        "default": Background(ros2, tmp / "default.log", "launch", "roll_predictor",
                              "roll_predictor.launch.py", "namespace:=truck1"),
        "custom": Background(ros2, tmp / "custom.log", "launch", "roll_predictor",
                             "roll_predictor.launch.py", "namespace:=truck2",
                             f"vehicle_file:={truck}", "imu_topic:=/sensors/imu",
                             "speed_topic:=odom/speed", "use_sim_time:=true"),
        "run": Background(ros2, tmp / "run.log", "run", "roll_predictor",
                          "roll_predictor_node", "--ros-args", "-r", "__node:=rp2",
                          "-p", "vehicle_preset:=paper_unloaded"),
    }
    try:
        with ThreadPoolExecutor(max_workers=8) as pool:
            bad = {args: pool.submit(_run, ros2, "run", "roll_predictor", "roll_predictor_node",
                                     "--ros-args", *args) for args, _ in BAD_RUNS}
            up = {k: pool.submit(_wait_up, ros2, p, NODES[k]) for k, p in procs.items()}
            results = {("get", k): f.result() for k, f in up.items()}
            jobs = {("dump", k): pool.submit(_run, ros2, "param", "dump", *CLI, NODES[k])
                    for k in procs}
            jobs.update({("info", k): pool.submit(_node_info, ros2, NODES[k]) for k in procs})
            jobs["set"] = pool.submit(_param_set_then_get, ros2, NODES["run"],
                                      "filter.min_speed", "100.0")
            results.update({key: f.result() for key, f in jobs.items()})
            results.update({("bad", args): f.result() for args, f in bad.items()})
        yield procs, results
    finally:
        for proc in procs.values():
            proc.stop()


def _node_info(ros2, node, attempts=3):
    """``ros2 node info node``, asked again while the graph does not list the node yet.

    The node answers parameter services before every CLI's discovery has seen its endpoints
    (a 2-core machine under load): "Unable to find node" is then a timing, not a failure.
    """
    for _ in range(attempts):
        info = _run(ros2, "node", "info", *CLI, node)
        if info.returncode == 0 or "Unable to find node" not in info.stdout + info.stderr:
            return info
    return info


def _subscriptions(info: subprocess.CompletedProcess) -> set[str]:
    """Topics under "Subscribers:" of ``ros2 node info``."""
    assert info.returncode == 0, info.stderr
    section = info.stdout.split("Subscribers:")[1].split("Publishers:")[0]
    return {line.strip().split(":")[0] for line in section.splitlines() if line.strip()}


def test_launch_with_default_arguments(graph):
    _, results = graph
    assert results["get", "default"] == "String value is: paper_loaded"
    values = _parameters(results["dump", "default"].stdout, NODES["default"])
    assert values["vehicle.mass"] == LOADED_MASS and values["use_sim_time"] is False
    assert {"/truck1/imu/data", "/truck1/vehicle/steering_angle",
            "/truck1/vehicle/speed"} <= _subscriptions(results["info", "default"])


def test_launch_with_a_vehicle_file_and_remapped_inputs(graph):
    _, results = graph
    assert results["get", "custom"] == "String value is: paper_unloaded"
    values = _parameters(results["dump", "custom"].stdout, NODES["custom"])
    assert values["vehicle.mass"] == 5000.0 and values["use_sim_time"] is True
    assert values["vehicle.yaw_inertia"] == PRESETS["paper_unloaded"].yaw_inertia
    subscriptions = _subscriptions(results["info", "custom"])
    assert {"/sensors/imu", "/truck2/odom/speed", "/truck2/vehicle/steering_angle"} <= \
        subscriptions
    assert "/truck2/imu/data" not in subscriptions


def test_run_param_get_and_rejected_set(graph):
    _, results = graph
    assert results["get", "run"] == "String value is: paper_unloaded"
    values = _parameters(results["dump", "run"].stdout, NODES["run"])
    assert values["vehicle.mass"] == UNLOADED_MASS
    rejected, after = results["set"]
    assert "Setting parameter failed" in rejected.stdout + rejected.stderr
    assert "filter.min_speed" in rejected.stdout + rejected.stderr
    assert after.stdout.strip() == "Double value is: 3.0"


def test_everything_stops_cleanly_on_sigint(graph):
    procs, _ = graph
    for name, proc in procs.items():
        code = proc.stop()
        out = proc.output()
        assert "Traceback" not in out and "TypeError" not in out, out
        if name == "run":
            assert code == 0, out
        else:  # ros2 launch: the node finished cleanly on the forwarded SIGINT
            assert code == 0 and "process has finished cleanly" in out, out


def test_run_with_bad_parameters_exits_1_with_one_line(graph):
    _, results = graph
    for args, expected in BAD_RUNS:
        got = results["bad", args]
        lines = [line for line in (got.stdout + got.stderr).splitlines()
                 if line.strip() and not line.startswith("[ros2run]")]  # ros2 run's own line
        assert got.returncode == 1 and len(lines) == 1 and expected in lines[0], lines
