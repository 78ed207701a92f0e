"""Test support for the product's ROS tests: per-run environment, in-process nodes, node processes.

Every ROS process a test starts runs with the product's environment and the run's own domain id, is
waited for through the graph (never a fixed sleep) and is stopped and reaped before the test ends.
"""
from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.node import Node

from ibvs_common.graph import wait_for_nodes, wait_until
from ibvs_common.processes import ManagedProcess, find_executable
from ibvs_common.ros_env import DOMAIN_DRAWS, MAX_DOMAIN_ID, domain_free, ros_environment

ORPHAN_MIN_AGE_S = 10.0
"""A Fast DDS file younger than this is never taken for an orphan (a participant of another test process
may not have mapped it yet)."""


def worker_domain_id(environ: Mapping[str, str] = os.environ) -> int | None:
    """The domain id of this test process: ``IBVS_TEST_DOMAIN_ID`` when set; under pytest-xdist, worker
    ``gwN`` of ``C`` takes the run's domain + 1 + N (+ C, + 2C, ... past a domain in use or held; wrapped in
    1..101), so the workers' graphs never meet; else None (the run's ``ROS_DOMAIN_ID``, or a fresh one)."""
    if "IBVS_TEST_DOMAIN_ID" in environ:
        return int(environ["IBVS_TEST_DOMAIN_ID"])
    worker = environ.get("PYTEST_XDIST_WORKER", "")
    if not worker.startswith("gw"):
        return None
    index, count = int(worker[2:]), int(environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    run = int(environ.get("ROS_DOMAIN_ID", "0") or 0)
    candidates = [1 + (run + index + count * draw) % MAX_DOMAIN_ID for draw in range(DOMAIN_DRAWS)]
    return next((domain for domain in candidates if domain_free(domain)), candidates[0])


def configure_test_environment(log_dir: Path) -> dict[str, str]:
    """Force the product's ROS environment (this process's domain id, logs in ``log_dir``) on it."""
    env = ros_environment(log_dir=log_dir, domain_id=worker_domain_id())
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


def orphaned_fastdds_files(before: set[Path], min_age_s: float = ORPHAN_MIN_AGE_S) -> list[Path]:
    """The Fast DDS files that appeared since ``before``, are at least ``min_age_s`` old and that no live
    process maps (a segment's ``_el`` lock and a port's mutex count as mapped with their segment): what a
    process that did not exit cleanly leaves behind."""
    mapped = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            mapped |= {line.split()[-1] for line in maps.read_text().splitlines() if "/dev/shm/" in line}
        except OSError:
            continue
    orphans = []
    for path in sorted(fastdds_files() - before):
        owner = str(path)[:-3] if path.name.endswith("_el") else str(path)
        if path.name.startswith("sem."):
            owner = "/dev/shm/" + path.name[len("sem."):-len("_mutex")]
        try:
            young = time.time() - path.stat().st_mtime < min_age_s
        except OSError:
            continue
        if owner not in mapped and not young:
            orphans.append(path)
    return orphans


def remove_orphaned_fastdds_files(before: set[Path]) -> list[Path]:
    """Delete the orphaned Fast DDS files (:func:`orphaned_fastdds_files`): what a SIGKILLed node leaves
    behind (a node that exits cleanly removes its own). Returns the removed files."""
    orphans = orphaned_fastdds_files(before)
    for path in orphans:
        path.unlink(missing_ok=True)
    return orphans


__all__ = ["configure_test_environment", "fastdds_files", "node_process", "orphaned_fastdds_files", "python_process",
           "remove_orphaned_fastdds_files", "ros_probe_node", "worker_domain_id", "wait_for_nodes", "wait_until"]
