"""A node that comes up, reports on /diagnostics and shuts down cleanly: the start of every node."""
from rclpy.node import Node

from kite_common.diagnostics import OK, Diagnostics


class MinimalNode(Node):
    def __init__(self, name: str, summary: str):
        super().__init__(name)
        self._summary = summary
        self.diagnostics = Diagnostics(self, lambda: (OK, self._summary, {}))
        self.get_logger().info(f'{name} up: {summary}')
