"""The standard main of every node: init, spin, and a clean exit 0 on SIGINT or SIGTERM."""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def run_node(factory: Callable[[], Node], args=None) -> int:
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal can shut the context down while spin is inside rcl; that is a clean stop too.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            shutdown = getattr(node, 'before_exit', None)
            if shutdown:
                shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
