"""``ibvs_launch``: start the pipeline's nodes as separate processes from a profile (no ``ros2 launch``).

A profile (``config/<profile>.yaml`` of this package, or a file path) lists the nodes with their package,
executable, parameter files and stop rank. The launcher gives every process the product's ROS
environment (LOCALHOST discovery, one fresh domain id for the run, the Fast DDS profile, a log
directory), waits until all nodes are in the graph, streams their logs with a ``[name]`` prefix and on
Ctrl-C / SIGTERM / ``--duration`` stops them in rank order (the controller first, so the robot gets a
zero command, then the driver, which stops the robot). Exit code 1 when a node dies or fails to start (a
node that exits during start-up ends the launch at once), 2 on a bad profile.

A node's ``cpus`` and ``realtime_priority`` (or ``--cpus`` / ``--realtime-priority`` for every node) pin it
to cores and run it under ``SCHED_FIFO``; a profile's ``cpu_latency_us`` (or ``--cpu-latency-us``) holds the
kernel's CPU latency request at that many microseconds while the pipeline runs (:mod:`ibvs_common.scheduling`).

A profile with ``composed: true`` (or ``--composed``) runs every node that its package registers as a
component in one ``ibvs_composed`` process under one executor (:mod:`ibvs_bringup.composed`), with the same
names, topics and parameters; other nodes (tools), and those with ``compose: false``, keep their own processes.

``--namespace cell1`` pushes every node into ``/cell1``: their relative topics and services follow
(``/cell1/features/stereo``, ``/cell1/joint_states``), ``/diagnostics`` stays global (its statuses carry
the nodes' full names), and ``/clock`` is remapped to ``/cell1/clock`` so that two simulated cells in one
domain each keep their own simulated time.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import yaml

from ibvs_common.paths import package_share
from ibvs_common.processes import ManagedProcess, find_executable
from ibvs_common.ros_env import ros_environment
from ibvs_common.scheduling import CpuLatencyRequest, Scheduling
from ibvs_core.errors import IbvsInputError


class ProfileError(IbvsInputError):
    """A launch profile is missing or malformed, or names a parameter file that does not exist."""


@dataclass(frozen=True)
class NodeSpec:
    """One process of a profile."""

    name: str
    package: str
    executable: str
    parameters: tuple[str, ...] = ()
    stop_rank: int = 2
    arguments: tuple[str, ...] = ()
    scheduling: Scheduling = Scheduling()
    compose: bool = True
    """False: the node keeps its own process in a composed profile (e.g. the simulator, whose physics would
    hold the composed process's interpreter lock)."""

    def command(self, use_sim_time: bool, namespace: str = "") -> list[str]:
        """Command line: the executable and its :meth:`ros_arguments`."""
        return [find_executable(self.package, self.executable), *self.ros_arguments(use_sim_time, namespace)]

    def ros_arguments(self, use_sim_time: bool, namespace: str = "") -> list[str]:
        """``--ros-args``: node name (and namespace, with ``/clock`` in it), parameter files, then
        ``use_sim_time`` and the extra arguments (rcl gives a ``-p`` given before a parameter file a lower
        precedence than the file's node entries, so every ``-p`` comes after the files)."""
        arguments = ["--ros-args", "-r", f"__node:={self.name}"]
        if namespace:
            arguments += ["-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock"]
        for reference in self.parameters:
            arguments += ["--params-file", str(resolve_package_file(reference))]
        return arguments + ["-p", f"use_sim_time:={'true' if use_sim_time else 'false'}", *self.arguments]


@dataclass(frozen=True)
class Profile:
    """A named set of nodes and settings."""

    name: str
    description: str
    use_sim_time: bool
    nodes: tuple[NodeSpec, ...] = field(default_factory=tuple)
    composed: bool = False
    cpu_latency_us: int | None = None


def with_recorder(profile: Profile, topics: Sequence[str], output: Path) -> Profile:
    """The profile plus an ``ibvs_record`` node recording ``topics`` to ``output`` (stopped last)."""
    listed = "[" + ", ".join(f"'{t}'" for t in topics) + "]"
    recorder = NodeSpec("ibvs_recorder", "ibvs_tools", "ibvs_record", (), 3,
                        ("-p", f"topics:={listed}", "-p", f"output:={Path(output).resolve()}"))
    return dataclasses.replace(profile, description=profile.description + f", recording to {output}",
                               nodes=profile.nodes + (recorder,))


def with_scheduling(profile: Profile, scheduling: Scheduling) -> Profile:
    """The profile with every node on ``scheduling``'s cores and priority."""
    return dataclasses.replace(profile, nodes=tuple(dataclasses.replace(n, scheduling=scheduling)
                                                    for n in profile.nodes))


def with_scheduling_arguments(profile: Profile, args: argparse.Namespace) -> Profile:
    """The profile with the :func:`add_scheduling_arguments` options that were given."""
    if args.realtime_priority or args.cpus:
        profile = with_scheduling(profile, scheduling_of(args))
    if args.cpu_latency_us is not None:
        profile = dataclasses.replace(profile, cpu_latency_us=args.cpu_latency_us)
    return profile


def record_topics(value: str) -> list[str]:
    """``--record`` value: comma-separated topic names, where ``default`` stands for the recorder's set."""
    from ibvs_tools.recorder import DEFAULT_TOPICS

    topics: list[str] = []
    for item in (t.strip() for t in value.split(",")):
        for topic in (DEFAULT_TOPICS if item == "default" else [item] if item else []):
            if topic not in topics:
                topics.append(topic)
    return topics


def resolve_package_file(reference: str) -> Path:
    """``package:relative/path`` -> the file in the package's share directory; other strings are paths."""
    package, sep, relative = reference.partition(":")
    path = package_share(package) / relative if sep else Path(reference)
    if not path.is_file():
        raise ProfileError(f"parameter file {reference!r} not found at {path}")
    return path


def load_profile(name_or_path: str) -> Profile:
    """Load a profile by name (from this package's config) or by YAML file path."""
    path = Path(name_or_path)
    if not path.is_file():
        path = package_share("ibvs_bringup") / "config" / f"{name_or_path}.yaml"
    try:
        data = yaml.safe_load(path.read_text())
        nodes = tuple(NodeSpec(name=n["name"], package=n["package"], executable=n["executable"],
                               parameters=tuple(n.get("parameters", ())), stop_rank=int(n.get("stop_rank", 2)),
                               arguments=tuple(str(a) for a in n.get("arguments", ())),
                               scheduling=Scheduling(tuple(int(c) for c in n.get("cpus", ())),
                                                     int(n.get("realtime_priority", 0))),
                               compose=bool(n.get("compose", True)))
                      for n in data["nodes"])
        latency = data.get("cpu_latency_us")
        return Profile(name=path.stem, description=str(data.get("description", "")),
                       use_sim_time=bool(data.get("use_sim_time", False)), nodes=nodes,
                       composed=bool(data.get("composed", False)),
                       cpu_latency_us=None if latency is None else int(latency))
    except FileNotFoundError as exc:
        raise ProfileError(f"profile {name_or_path!r} not found ({path})") from exc
    except (KeyError, TypeError, ValueError, yaml.YAMLError) as exc:
        raise ProfileError(f"profile {path} is malformed: {exc!r}") from exc


def namespaced(namespace: str) -> str:
    """``cell1``, ``/cell1`` or ``/cell1/`` -> ``/cell1``; empty for the root."""
    parts = [part for part in namespace.split("/") if part]
    return "/" + "/".join(parts) if parts else ""


def wait_for_graph(node_names: Sequence[str], timeout: float, abort: Callable[[], bool]) -> set[str]:
    """Observe the graph from this process until all nodes (fully qualified names) are present, or
    ``abort()`` holds; returns the names still missing."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ibvs_common.graph import node_names as graph_node_names
    from ibvs_common.graph import wait_until

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    try:
        observer = rclpy.create_node("ibvs_launch_observer")
        try:
            wanted = set(node_names)
            wait_until(observer, lambda: wanted <= graph_node_names(observer) or abort(), timeout)
            return wanted - graph_node_names(observer)
        finally:
            observer.destroy_node()
    finally:
        rclpy.try_shutdown()


class Pipeline:
    """The processes of a profile: started together, watched, stopped in rank order."""

    def __init__(self, profile: Profile, env: dict[str, str], output: TextIO | None = sys.stdout,
                 namespace: str = "") -> None:
        self.profile, self.env, self.output = profile, env, output
        self.namespace = namespaced(namespace)
        self.processes: list[tuple[NodeSpec, ManagedProcess]] = []
        self.cpu_latency: CpuLatencyRequest | None = None

    def __enter__(self) -> Pipeline:
        if self.profile.cpu_latency_us is not None:
            self.cpu_latency = CpuLatencyRequest(self.profile.cpu_latency_us).__enter__()
        try:
            for spec, command in self.commands():
                self.processes.append((spec, ManagedProcess(spec.name, command, self.env, output=self.output,
                                                            scheduling=spec.scheduling)))
        except BaseException:
            self.stop()
            raise
        return self

    def commands(self) -> list[tuple[NodeSpec, list[str]]]:
        """One command per process: every node alone, or (composed) the registered components together in
        stop-rank order, as one ``composed`` process of the lowest rank among them, and the others alone."""
        from ibvs_bringup.composed import registered_components

        sim_time, namespace = self.profile.use_sim_time, self.namespace
        composable = registered_components() if self.profile.composed else {}
        members = sorted((s for s in self.profile.nodes if s.executable in composable and s.compose),
                         key=lambda s: s.stop_rank)
        commands = [(spec, spec.command(sim_time, namespace)) for spec in self.profile.nodes if spec not in members]
        if members:
            nodes = [[spec.executable, spec.ros_arguments(sim_time, namespace)] for spec in members]
            scheduling = Scheduling()
            for spec in members:
                scheduling = scheduling.merged(spec.scheduling)
            composed = NodeSpec("composed", "ibvs_bringup", "ibvs_composed", stop_rank=members[0].stop_rank,
                                scheduling=scheduling)
            commands.insert(0, (composed, [find_executable("ibvs_bringup", "ibvs_composed"), json.dumps(nodes)]))
        return commands

    def __exit__(self, *_: object) -> None:
        self.stop()

    @property
    def node_names(self) -> list[str]:
        """Fully qualified names of the profile's nodes."""
        return [f"{self.namespace}/{spec.name}" for spec in self.profile.nodes]

    def dead(self) -> list[tuple[str, int]]:
        """Nodes that have exited, with their exit codes."""
        return [(spec.name, proc.poll()) for spec, proc in self.processes if proc.poll() is not None]

    def stop(self) -> list[tuple[str, int]]:
        """Stop every node (controller first, then driver, then the rest); returns the unclean exits."""
        unclean = []
        for spec, proc in sorted(self.processes, key=lambda item: item[0].stop_rank):
            was_running = proc.poll() is None
            code = proc.stop()
            if was_running and code != 0:
                unclean.append((spec.name, code))
        self.processes = []
        if self.cpu_latency is not None:
            self.cpu_latency.close()
        return unclean


def run(profile: Profile, duration: float | None, wait_timeout: float, env: dict[str, str],
        namespace: str = "") -> int:
    """Start the profile's nodes, supervise them, stop them; returns the exit code."""
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    pipeline = Pipeline(profile, env, namespace=namespace)
    print(f"ibvs_launch: profile {profile.name} ({profile.description}), ROS_DOMAIN_ID={env['ROS_DOMAIN_ID']}, "
          f"namespace {pipeline.namespace or '/'}, {'composed' if profile.composed else 'one process per node'}, "
          f"logs in {env['ROS_LOG_DIR']}", flush=True)
    exit_code = 0
    with pipeline:
        missing = wait_for_graph(pipeline.node_names, wait_timeout, abort=lambda: bool(pipeline.dead()))
        if pipeline.dead():
            print(f"ibvs_launch: node(s) exited during start-up: {pipeline.dead()}", flush=True)
            exit_code = 1
        elif missing:
            print(f"ibvs_launch: nodes not in the graph after {wait_timeout:.0f} s: {sorted(missing)}", flush=True)
            exit_code = 1
        else:
            print(f"ibvs_launch: all {len(profile.nodes)} nodes are up", flush=True)
        deadline = None if duration is None else time.monotonic() + duration
        while not exit_code and not stop.is_set() and (deadline is None or time.monotonic() < deadline):
            if pipeline.dead():
                print(f"ibvs_launch: node(s) died: {pipeline.dead()}", flush=True)
                exit_code = 1
            stop.wait(0.1)
        for name, code in pipeline.stop():
            print(f"ibvs_launch: {name} exited with {code} on stop", flush=True)
            exit_code = 1
    print(f"ibvs_launch: stopped ({'ok' if exit_code == 0 else 'FAILED'})", flush=True)
    return exit_code


def add_scheduling_arguments(parser: argparse.ArgumentParser) -> None:
    """``--realtime-priority``, ``--cpus`` (every node) and ``--cpu-latency-us`` (see :mod:`ibvs_common.scheduling`)."""
    parser.add_argument("--realtime-priority", type=int, default=0, metavar="P",
                        help="run every node under SCHED_FIFO at priority P (1-99; needs CAP_SYS_NICE)")
    parser.add_argument("--cpus", default="", metavar="LIST", help="pin every node to these cores, e.g. 1 or 0,1")
    parser.add_argument("--cpu-latency-us", type=int, default=None, metavar="US",
                        help="hold the kernel's CPU wake-up latency request at US microseconds while the pipeline "
                             "runs (0: idle cores poll; /dev/cpu_dma_latency, needs root)")


def scheduling_of(args: argparse.Namespace) -> Scheduling:
    """The scheduling of :func:`add_scheduling_arguments`' options."""
    try:
        cpus = tuple(int(c) for c in args.cpus.split(",") if c.strip())
    except ValueError as exc:
        raise ProfileError(f"--cpus must list core numbers, got {args.cpus!r}") from exc
    return Scheduling(cpus, args.realtime_priority)


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog="ibvs_launch", description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="sim_static", help="profile name or YAML path")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--wait-timeout", type=float, default=30.0, help="seconds to wait for the graph")
    parser.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: a fresh one)")
    parser.add_argument("--log-dir", default=None, help="ROS_LOG_DIR for all nodes")
    parser.add_argument("--namespace", default="", help="run every node under this namespace (e.g. cell1)")
    parser.add_argument("--composed", action="store_true",
                        help="the pipeline's nodes in one process under one executor (as the profile's composed: true)")
    add_scheduling_arguments(parser)
    parser.add_argument("--record", default=None, metavar="TOPICS",
                        help="record to MCAP: 'default' or comma-separated topics")
    parser.add_argument("--record-file", type=Path, default=None, help="MCAP file (default recording_<time>.mcap)")
    args = parser.parse_args(argv)
    try:
        profile = load_profile(args.profile)
        if args.composed:
            profile = dataclasses.replace(profile, composed=True)
        profile = with_scheduling_arguments(profile, args)
        if args.record:
            profile = with_recorder(profile, record_topics(args.record),
                                    args.record_file or Path(time.strftime("recording_%Y%m%d_%H%M%S.mcap")))
        env = ros_environment(domain_id=args.domain_id, log_dir=args.log_dir)
        os.environ.update(env)
        return run(profile, args.duration, args.wait_timeout, env, args.namespace)
    except IbvsInputError as exc:
        print(f"ibvs_launch: {exc}", file=sys.stderr, flush=True)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
