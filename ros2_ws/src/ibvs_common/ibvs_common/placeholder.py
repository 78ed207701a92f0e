"""A node that holds a place in the graph until its package's issue fills it in.

It spins, answers graph queries and reports on ``/diagnostics`` (level WARN) that it does nothing yet,
so nobody mistakes it for a working stage of the pipeline.
"""
from __future__ import annotations

from rclpy.node import Node

from ibvs_common.diagnostics import DiagnosticsPublisher


class PlaceholderNode(Node):
    """Publishes a WARN status once a second naming what the real node will do."""

    def __init__(self, node_name: str, role: str) -> None:
        super().__init__(node_name)
        self._role = role
        self._diagnostics = DiagnosticsPublisher(self, "status")
        self.create_timer(1.0, self._report)

    def _report(self) -> None:
        self._diagnostics.publish("warn", f"placeholder: {self._role} is not implemented yet")
