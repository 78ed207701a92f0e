"""Waiting on the ROS graph: nodes present, publishers and subscribers matched (never a fixed sleep)."""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node


def wait_until(node: Node, condition: Callable[[], bool], timeout: float, spin_period: float = 0.05,
               executor: Executor | None = None) -> bool:
    """Spin ``node`` (in its own context) until ``condition()`` holds or ``timeout`` seconds pass: with
    ``executor``, one ``node`` is already added to (a long-running observer's: the nodes' ``EventsExecutor``
    spins at a fraction of the CPU time rclpy's Python executor takes), else a ``SingleThreadedExecutor`` of
    this call's own."""
    own = executor is None
    if own:
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while not condition():
            if time.monotonic() >= deadline:
                return False
            executor.spin_once(timeout_sec=spin_period)
        return True
    finally:
        if own:
            executor.remove_node(node)
            executor.shutdown()


def node_names(node: Node) -> set[str]:
    """Fully qualified names of the nodes ``node`` currently sees."""
    return {(ns.rstrip("/") + "/" + name) for name, ns in node.get_node_names_and_namespaces()}


def wait_for_nodes(node: Node, names: Iterable[str], timeout: float, executor: Executor | None = None) -> set[str]:
    """Wait until every fully qualified node name is in the graph; returns the names still missing."""
    wanted = set(names)
    wait_until(node, lambda: wanted <= node_names(node), timeout, executor=executor)
    return wanted - node_names(node)
