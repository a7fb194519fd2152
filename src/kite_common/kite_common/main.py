"""The standard main of every node: init, spin, and a clean exit 0 on SIGINT or SIGTERM."""
from __future__ import annotations

import signal
import sys
import threading
from typing import Callable, Optional

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.node import Node


def run_node(factory: Callable[[], Node], args=None, executor: Optional[Callable[[], Executor]] = None) -> int:
    """executor: a factory of the executor to spin with (default rclpy.spin's single-threaded one)."""
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    spinner = None
    try:
        node = factory()
        if executor is None:
            rclpy.spin(node)
        else:
            spinner = executor()
            spinner.add_node(node)
            spinner.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal can shut the context down while spin is inside rcl; that is a clean stop too.
        if rclpy.ok():
            raise
    finally:
        # rclpy chains SIGINT to Python's handler: a second KeyboardInterrupt must not cut the clean-up
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        if node is not None:
            shutdown = getattr(node, 'before_exit', None)
            if shutdown:
                shutdown()
            if spinner is not None:
                spinner.shutdown(timeout_sec=1.0)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
