"""Fixtures shared by every package's tests (the run's ROS environment, a probe node) and the test tiers.

A test is ``e2e`` when its module says so (``pytestmark = pytest.mark.e2e``), else ``ros`` when it uses the
``ros_env`` fixture (it starts ROS nodes), else ``unit``: ``bash scripts/run_tests.sh -m unit`` runs the
pure tier alone.
"""
import pytest

from ibvs_testing import configure_test_environment, fastdds_files, remove_orphaned_fastdds_files, ros_probe_node


def pytest_collection_modifyitems(items):
    for item in items:
        if item.get_closest_marker("e2e"):
            continue
        item.add_marker(pytest.mark.ros if "ros_env" in item.fixturenames else pytest.mark.unit)


@pytest.fixture(scope="session")
def ros_env(tmp_path_factory):
    """The product's ROS environment for this test process (its own domain id, logs in a temp dir). At the end of
    the run, the Fast DDS shared-memory files that appeared during it and that no live process maps (left by
    a node that did not exit cleanly) are removed, and named."""
    before = fastdds_files()
    yield configure_test_environment(tmp_path_factory.mktemp("ros_log"))
    removed = remove_orphaned_fastdds_files(before)
    if removed:
        print(f"\nros_env: removed {len(removed)} orphaned Fast DDS files: {', '.join(p.name for p in removed)}")


@pytest.fixture
def probe(ros_env):
    """An rclpy node in its own context, for observing and driving the graph from a test."""
    with ros_probe_node() as node:
        yield node
