"""``/diagnostics``: a node's health (railvib_ros.protocol.health) as diagnostic_msgs, for
``rqt_robot_monitor`` and ``diagnostic_aggregator``."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header

from railvib_ros.protocol import graph
from railvib_ros.protocol.health import Health

__all__ = ['DiagnosticsPublisher']

HARDWARE_ID = 'railvib_ros'


class DiagnosticsPublisher:
    """Publishes one DiagnosticStatus per report for ``node`` (name: its full name)."""

    def __init__(self, node: Node) -> None:
        self._node = node
        self._publisher = node.create_publisher(DiagnosticArray, graph.DIAGNOSTICS_TOPIC, 10)

    def publish(self, health: Health) -> None:
        """Send ``health`` now, stamped with the node's clock."""
        status = DiagnosticStatus(
            level=bytes([health.level]), name=self._node.get_fully_qualified_name(),
            message=health.message, hardware_id=HARDWARE_ID,
            values=[KeyValue(key=key, value=value) for key, value in health.values.items()])
        self._publisher.publish(DiagnosticArray(
            header=Header(stamp=self._node.get_clock().now().to_msg()), status=[status]))
