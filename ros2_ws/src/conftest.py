"""Fixtures shared by every package's tests: the run's ROS environment and a probe node."""
import pytest

from ibvs_common.testing import configure_test_environment, ros_probe_node


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory):
    """The product's ROS environment for this test run (fresh domain id, logs in a temp dir)."""
    return configure_test_environment(tmp_path_factory.mktemp("ros_log"))


@pytest.fixture
def probe(ros_env):
    """An rclpy node in its own context, for observing and driving the graph from a test."""
    with ros_probe_node() as node:
        yield node
