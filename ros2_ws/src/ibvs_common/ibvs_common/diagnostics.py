"""Building ``/diagnostics`` messages (diagnostic_msgs) from plain key/value status."""
from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN, "error": DiagnosticStatus.ERROR,
          "stale": DiagnosticStatus.STALE}


class DiagnosticsPublisher:
    """Publishes one ``DiagnosticStatus`` per call on ``/diagnostics``, named ``<node>: <component>``."""

    def __init__(self, node: Node, component: str, hardware_id: str = "") -> None:
        self._node = node
        self._name = f"{node.get_fully_qualified_name().lstrip('/')}: {component}"
        self._hardware_id = hardware_id
        self._publisher = node.create_publisher(DiagnosticArray, "/diagnostics", 10)

    def publish(self, level: str, message: str, values: Mapping[str, object] | None = None) -> None:
        """Send the current status; ``level`` is one of ``ok``, ``warn``, ``error``, ``stale``."""
        status = DiagnosticStatus(level=LEVELS[level], name=self._name, message=message,
                                  hardware_id=self._hardware_id,
                                  values=[KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(array)
