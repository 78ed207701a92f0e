"""Start-up and clean shutdown shared by every node of the product.

rclpy's own signal handler would tear the context down before a node can send its last message, so the
runner installs its own SIGINT/SIGTERM handlers (``SignalHandlerOptions.NO``), stops spinning on a signal,
calls the node's ``on_shutdown()`` (e.g. the driver stops the robot, the controller sends a zero
command) while the context is still valid, then shuts rclpy down.

The executor is rclpy's C++ ``EventsExecutor`` (``rclpy.experimental``): it dispatches each ready entity
without rebuilding a wait set in Python, which costs the ``SingleThreadedExecutor`` about 0.5-1 ms per
wake-up on this product's nodes (measured: a small-message round trip between two processes 0.14 ms
against 0.66 ms). ``IBVS_EXECUTOR=single`` selects the ``SingleThreadedExecutor`` instead.

Each process creates its nodes (and so its DDS participant) while it holds a machine-wide file lock
(:func:`participant_creation_lock`): Fast DDS picks each participant's shared-memory ports by trying them,
and participants created at the same moment on a loaded machine can collide on one port
(``RTPS_TRANSPORT_SHM Error: Failed init_port ...: open_and_lock_file failed``, eProsima/Fast-DDS#6117,
ros2/rmw_fastrtps#860); such a node never joined the graph here (seen twice in one day with two benchmark
shards and the test suite on two cores). The lock serializes only the creation; the imports before it
and a node's ``on_start()`` after it (the simulator's world) still run in parallel.

With ``IBVS_PROFILE_DIR`` set, the spin loop runs under cProfile and its statistics are written at shutdown
to ``$IBVS_PROFILE_DIR/<node name>.<pid>.prof`` (read them with ``python -m pstats``): where a node's time
goes during a trial, in its own process.
"""
from __future__ import annotations

import cProfile
import os
import signal
import sys
import tempfile
import threading
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ibvs_common.processes import machine_lock
from ibvs_common.ros_env import apply_ros_environment
from ibvs_core.errors import IbvsInputError

SPIN_PERIOD_S = 0.05
PROFILE_DIR_VARIABLE = "IBVS_PROFILE_DIR"
STARTUP_ERROR_EXIT_CODE = 2
EXECUTOR_VARIABLE = "IBVS_EXECUTOR"
EXECUTORS = ("events", "single")
PARTICIPANT_LOCK_PATH = Path(tempfile.gettempdir()) / f"ibvs_dds_participant.{os.getuid()}.lock"
PARTICIPANT_LOCK_TIMEOUT_S = 30.0


def participant_creation_lock(path: Path = PARTICIPANT_LOCK_PATH,
                              timeout_s: float = PARTICIPANT_LOCK_TIMEOUT_S) -> AbstractContextManager[bool]:
    """The machine-wide lock under which the product's processes create their DDS participants; it yields
    whether it was acquired (after ``timeout_s`` the caller goes on without it: a stuck holder must not stop
    the robot's nodes from starting)."""
    return machine_lock(path, timeout_s)


def make_executor(context: Context | None = None) -> Executor:
    """The executor ``IBVS_EXECUTOR`` names (``events``, the default, or ``single``) in ``context``."""
    name = os.environ.get(EXECUTOR_VARIABLE) or EXECUTORS[0]
    if name not in EXECUTORS:
        raise IbvsInputError(f"{EXECUTOR_VARIABLE} must be one of {EXECUTORS}, got {name!r}")
    return EventsExecutor(context=context) if name == "events" else SingleThreadedExecutor(context=context)


def run_node(make_node: Callable[[], Node], args: Sequence[str] | None = None) -> int:
    """Create the node with ``make_node`` (under :func:`participant_creation_lock`), call its ``on_start()``
    if it has one (the slow rest of its start-up, outside the lock), and spin it until SIGINT/SIGTERM; returns
    a process exit code.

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
    profiler: cProfile.Profile | None = None
    executor: Executor | None = None
    try:
        try:
            executor = make_executor()
            with participant_creation_lock():
                for make_node in makers:
                    nodes.append(make_node())
            for node in nodes:
                on_start = getattr(node, "on_start", None)
                if on_start is not None:
                    on_start()
        except (IbvsInputError, ParameterException) as exc:
            print(f"start-up failed: {exc}", file=sys.stderr, flush=True)
            return STARTUP_ERROR_EXIT_CODE
        for node in nodes:
            executor.add_node(node)
        profile_dir = os.environ.get(PROFILE_DIR_VARIABLE)
        profiler = cProfile.Profile() if profile_dir else None
        if profiler is not None:
            profiler.enable()
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    except ExternalShutdownException:
        pass
    finally:
        if profiler is not None:
            profiler.disable()
            os.makedirs(profile_dir, exist_ok=True)
            profiler.dump_stats(os.path.join(profile_dir, f"{nodes[0].get_name()}.{os.getpid()}.prof"))
        for node in nodes:
            on_shutdown = getattr(node, "on_shutdown", None)
            if on_shutdown is not None and rclpy.ok():
                on_shutdown()
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
