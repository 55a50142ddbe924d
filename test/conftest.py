"""Shared pytest setup: an isolated ROS domain per run and rclpy fixtures.

rclpy is imported lazily inside the fixtures so that the core tests run without it.
"""

import os
import subprocess
import sys
from pathlib import Path

# Keep concurrent test runs (and any other ROS graph on the machine) apart: one DDS domain per
# run, discovery limited to this host.  Set before rclpy is first imported or initialised.
if 'ROS_DOMAIN_ID' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 100)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import pytest  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _estimate_only():
    from roll_predictor.prediction.horizon import PredictionConfig

    return PredictionConfig(period=1.0)


#: For tests that assert on estimates only (state, roll moment arm, LTR now, activity): the
#: horizon at most once a second, which changes no estimate
#: (``test_load_estimation.py::test_the_horizon_period_changes_no_estimate``) and halves the run.
ESTIMATE_ONLY = _estimate_only()


def pytest_configure(config):
    config.addinivalue_line('markers', 'linter: style checks (ruff)')
    config.addinivalue_line('markers', 'packaging: colcon build and install layout checks')
    # lark (pulled in by rosidl via rclpy) imports the deprecated sre_* modules.
    config.addinivalue_line('filterwarnings', 'ignore:module .sre_:DeprecationWarning')


@pytest.fixture
def ros_context():
    """Yield a freshly initialised rclpy Context; shut it down afterwards."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(args=[], context=ctx)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


@pytest.fixture
def executor(ros_context):
    """Yield a SingleThreadedExecutor bound to ``ros_context``."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    try:
        yield ex
    finally:
        ex.shutdown()


@pytest.fixture(scope='session')
def install_dir(tmp_path_factory):
    """Run ``colcon build`` of the repo (out of tree, once per run); return the install prefix.

    Used by test_packaging.py (layout) and test_ros2cli.py (``ros2 run`` / ``ros2 launch``).
    """
    tmp = tmp_path_factory.mktemp('colcon')
    env = dict(os.environ)
    env['COLCON_HOME'] = str(tmp / 'colcon_home')  # ignore any user defaults.yaml
    env.pop('COLCON_DEFAULTS_FILE', None)
    cmd = [
        sys.executable, '-m', 'colcon', '--log-base', str(tmp / 'log'),
        'build', '--base-paths', str(REPO), '--packages-select', 'roll_predictor',
        '--build-base', str(tmp / 'build'), '--install-base', str(tmp / 'install'),
        '--merge-install', '--event-handlers', 'console_direct-',
    ]
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f'colcon build failed:\n{proc.stdout}\n{proc.stderr}'
    return tmp / 'install'
