"""Start-up and clean shutdown shared by every node of the product.

rclpy's own signal handler would tear the context down before a node can send its last message, so the
runner installs its own SIGINT/SIGTERM handlers (``SignalHandlerOptions.NO``), stops spinning on a signal,
calls the node's ``on_shutdown()`` (e.g. the driver stops the robot, the controller sends a zero
command) while the context is still valid, then shuts rclpy down.
"""
from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ibvs_common.ros_env import apply_ros_environment
from ibvs_core.errors import IbvsInputError

SPIN_PERIOD_S = 0.05


STARTUP_ERROR_EXIT_CODE = 2


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node with ``make_node`` and spin it until SIGINT/SIGTERM; returns a process exit code.

    An :class:`~ibvs_core.errors.IbvsInputError` while creating the node (a bad calibration or scenario
    file, a parameter outside its choices: the product's input errors name the bad item) or a parameter out
    of its range or of the wrong type (rclpy's ``ParameterException``) ends the process with one clear line
    on stderr and exit code 2 instead of a traceback.
    """
    return run_nodes([make_node], args)


def run_nodes(makers: Sequence[Callable[[], Node]], args: Sequence[str] | None = None) -> int:
    """:func:`run_node` for several nodes in one process, spun by one executor; they are created in order
    and shut down in the same order (``on_shutdown`` of each while the context is still valid)."""
    apply_ros_environment()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    nodes: list[Node] = []
    executor = SingleThreadedExecutor()
    try:
        try:
            for make_node in makers:
                nodes.append(make_node())
        except (IbvsInputError, ParameterException) as exc:
            print(f"start-up failed: {exc}", file=sys.stderr, flush=True)
            return STARTUP_ERROR_EXIT_CODE
        for node in nodes:
            executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except ExternalShutdownException:
        pass
    finally:
        for node in nodes:
            on_shutdown = getattr(node, "on_shutdown", None)
            if on_shutdown is not None and rclpy.ok():
                on_shutdown()
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
