"""A node's 1 Hz entry on /diagnostics (diagnostic_msgs/DiagnosticArray)."""
from __future__ import annotations

from typing import Callable, Dict, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)

Report = Tuple[int, str, Dict[str, object]]


class Diagnostics:
    """Publishes report() once per period, and at once when publish_now() is called (a fault)."""

    def __init__(self, node: Node, report: Callable[[], Report], period_s: float = 1.0,
                 hardware_id: str = ''):
        self._node = node
        self._report = report
        self._hw = hardware_id
        self._pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._timer = node.create_timer(period_s, self.publish_now)

    def publish_now(self) -> None:
        level, message, values = self._report()
        status = DiagnosticStatus(level=level, name=self._node.get_fully_qualified_name(),
                                  message=message, hardware_id=self._hw,
                                  values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
        header = Header(stamp=self._node.get_clock().now().to_msg())
        self._pub.publish(DiagnosticArray(header=header, status=[status]))
