"""``ibvs_composed``: several of the product's nodes in one process, spun by one executor (a profile's
``composed: true``).

Each node is named by its executable (``feature_tracker_node``); the ``ibvs_components`` entry points that
the packages register (the Python counterpart of rclcpp_components) give its class, or its factory for the
driver. Each node gets the command-line arguments of its own process (name remap, namespace, parameter
files, ``-p``) as node-local ``cli_args``, so it has the same name, topics and parameters as when it runs
alone, and inspection and recording see the same graph. rclpy has no intra-process transport: messages
between the nodes still go through the middleware; composing saves the process hops and the context
switches between processes, and costs the nodes one interpreter lock between them.

    ibvs_composed '[["feature_tracker_node", ["--ros-args", "-r", "__node:=feature_tracker"]], ...]'

The nodes are created and shut down in the order given (the launcher gives them in stop-rank order:
the controller's zero command goes out before the driver stops the robot).
"""
from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points

from rclpy.node import Node

from ibvs_common.node_runner import STARTUP_ERROR_EXIT_CODE, run_nodes
from ibvs_core.errors import IbvsInputError

COMPONENT_GROUP = "ibvs_components"


class CompositionError(IbvsInputError):
    """A composed node list is malformed or names an executable that no package registers as a component."""


def registered_components() -> dict[str, str]:
    """Executable name -> ``module:attribute`` of every registered component."""
    return {entry.name: entry.value for entry in entry_points(group=COMPONENT_GROUP)}


def node_makers(nodes: Sequence[tuple[str, Sequence[str]]]) -> list[Callable[[], Node]]:
    """One maker per ``(executable, arguments)``, each giving its node its own arguments."""
    registered = {entry.name: entry for entry in entry_points(group=COMPONENT_GROUP)}
    unknown = [executable for executable, _ in nodes if executable not in registered]
    if unknown:
        raise CompositionError(f"not registered as {COMPONENT_GROUP}: {unknown}; known: {sorted(registered)}")
    return [functools.partial(registered[executable].load(), cli_args=list(arguments), use_global_arguments=False)
            for executable, arguments in nodes]


def parse_nodes(text: str) -> list[tuple[str, list[str]]]:
    """The JSON node list of the command line."""
    try:
        nodes = json.loads(text)
        return [(str(executable), [str(a) for a in arguments]) for executable, arguments in nodes]
    except (ValueError, TypeError) as exc:
        raise CompositionError(f"expected a JSON list of [executable, [arguments...]], got {text[:80]!r}") from exc


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if len(argv) != 1:
            raise CompositionError("usage: ibvs_composed NODES_JSON")
        makers = node_makers(parse_nodes(argv[0]))
    except CompositionError as exc:
        print(f"ibvs_composed: {exc}", file=sys.stderr, flush=True)
        return STARTUP_ERROR_EXIT_CODE
    return run_nodes(makers)


if __name__ == "__main__":
    raise SystemExit(main())
