"""Shared pytest setup: an isolated ROS domain per run and rclpy fixtures.

rclpy is imported lazily inside the fixtures so that the core tests run without it.
"""

import os

# Keep concurrent test runs (and any other ROS graph on the machine) apart: one DDS domain per
# run, discovery limited to this host.  Set before rclpy is first imported or initialised.
if 'ROS_DOMAIN_ID' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 100)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

import pytest  # noqa: E402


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
