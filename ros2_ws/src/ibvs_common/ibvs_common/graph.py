"""Waiting on the ROS graph: nodes present, publishers and subscribers matched, services answering (never a
fixed sleep)."""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable

from rclpy.client import Client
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


def call_service(node: Node, client: Client, request, timeout: float, resend_after: float | None = None,
                 executor: Executor | None = None):
    """Call ``client``'s service with ``request`` and spin ``node`` for the response: ``None`` when the service
    does not appear or does not answer within ``timeout`` s. With ``resend_after`` (for an idempotent
    request only) the request is sent again after each ``resend_after`` s without an answer, and the first
    answer to any of them is taken: Fast DDS drops a response when the server has not matched the client's
    response reader within 100 ms of answering (ros2/rmw_fastrtps#842, open for Jazzy), the likeliest cause of
    the one lockstep trial here whose ``/sim/start`` went unanswered under load."""
    deadline = time.monotonic() + timeout
    if not wait_until(node, client.service_is_ready, timeout, executor=executor):
        return None
    futures = []
    answered = lambda: any(future.done() for future in futures)
    try:
        while True:
            futures.append(client.call_async(request))
            left = max(deadline - time.monotonic(), 0.0)
            if wait_until(node, answered, left if resend_after is None else min(resend_after, left),
                          executor=executor):
                return next(future for future in futures if future.done()).result()
            if time.monotonic() >= deadline:
                return None
    finally:
        for future in futures:
            if not future.done():
                client.remove_pending_request(future)
