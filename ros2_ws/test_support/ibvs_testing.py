"""Test support for the product's ROS tests: per-run environment, in-process nodes, node processes.

Every ROS process a test starts runs with the product's environment and the run's own domain id, is
waited for through the graph (never a fixed sleep) and is stopped and reaped before the test ends.
"""
from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.node import Node

from ibvs_common.graph import wait_for_nodes, wait_until
from ibvs_common.processes import ManagedProcess, find_executable
from ibvs_common.ros_env import ros_environment


def configure_test_environment(log_dir: Path) -> dict[str, str]:
    """Force the product's ROS environment (fresh domain id, logs in ``log_dir``) on this process."""
    env = ros_environment(log_dir=log_dir, domain_id=None if "IBVS_TEST_DOMAIN_ID" not in os.environ
                          else int(os.environ["IBVS_TEST_DOMAIN_ID"]))
    os.environ.update(env)
    return env


@contextlib.contextmanager
def ros_probe_node(name: str = "ibvs_test_probe") -> Iterator[Node]:
    """An rclpy node in its own context, shut down afterwards."""
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, context=context)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


@contextlib.contextmanager
def node_process(package: str, executable: str, env: Mapping[str, str], ros_args: Sequence[str] = (),
                 name: str | None = None) -> Iterator[ManagedProcess]:
    """Run a node executable as a process; it is stopped (SIGINT) and reaped on exit."""
    command = [find_executable(package, executable), "--ros-args", *ros_args]
    process = ManagedProcess(name or executable, command, env)
    try:
        yield process
    finally:
        process.stop()


@contextlib.contextmanager
def python_process(script: Path, env: Mapping[str, str], *args: str) -> Iterator[ManagedProcess]:
    """Run a helper script with this interpreter as a ROS process; stopped and reaped on exit."""
    process = ManagedProcess(script.stem, [sys.executable, str(script), *args], env)
    try:
        yield process
    finally:
        process.stop()


def fastdds_files() -> set[Path]:
    """The Fast DDS shared-memory files (segments, their ``_el`` locks, port mutexes) in /dev/shm."""
    return {p for p in Path("/dev/shm").glob("*fastrtps_*")}


def remove_orphaned_fastdds_files(before: set[Path]) -> list[Path]:
    """Delete the Fast DDS files that appeared since ``before`` and that no live process maps: what a
    SIGKILLed node leaves behind (a node that exits cleanly removes its own). Returns the removed files."""
    mapped = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            mapped |= {line.split()[-1] for line in maps.read_text().splitlines() if "/dev/shm/" in line}
        except OSError:
            continue
    removed = []
    for path in sorted(fastdds_files() - before):
        owner = str(path)[:-3] if path.name.endswith("_el") else str(path)
        if path.name.startswith("sem."):
            owner = "/dev/shm/" + path.name[len("sem."):-len("_mutex")]
        if owner not in mapped:
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


__all__ = ["configure_test_environment", "fastdds_files", "node_process", "python_process", "remove_orphaned_fastdds_files",
           "ros_probe_node", "wait_for_nodes", "wait_until"]
