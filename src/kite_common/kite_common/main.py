"""The standard main of every node: init, spin, and a clean exit 0 on SIGINT or SIGTERM.

Signals are ours, not rclpy's: rclpy's handler chains to Python's, whose KeyboardInterrupt can land in
the middle of a callback (a recorder half-way through a chunk write, then finishing the file on top of
it), and it wakes the events executor from inside the signal, which can deadlock with the executor
it interrupted. A flag read between callbacks lets the running callback finish before before_exit()."""
from __future__ import annotations

import signal
import sys
from typing import Callable, List, Optional, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def run_node(factory: Callable[[], Node], args=None, executor: Optional[Callable[[], Executor]] = None,
             after_start: Optional[Callable[[], None]] = None) -> int:
    """executor: a factory of the executor to spin with (default rclpy's single-threaded one);
    after_start: called once the node exists, before spinning."""
    return run_nodes([factory], args, executor, after_start)


def run_nodes(factories: Sequence[Callable[[], Node]], args=None,
              executor: Optional[Callable[[], Executor]] = None,
              after_start: Optional[Callable[[], None]] = None) -> int:
    """Several nodes in one process on one executor (composition: a message between them does not leave
    the process); made in the order given, their before_exit() called in the reverse order."""
    stop = []
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda *_: stop.append(True))
    nodes: List[Node] = []
    spinner = None
    try:
        for factory in factories:
            nodes.append(factory())
        if after_start is not None:
            after_start()
        spinner = (executor or SingleThreadedExecutor)()
        for node in nodes:
            spinner.add_node(node)
        while not stop and rclpy.ok():
            spinner.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # the context shut down from elsewhere while spin was inside rcl is a clean stop too
        if rclpy.ok():
            raise
    finally:
        for node in reversed(nodes):
            shutdown = getattr(node, 'before_exit', None)
            if shutdown:
                shutdown()
        if nodes:
            # then the order rclpy's own handler gave: the context first, the executor and the nodes after it
            rclpy.try_shutdown()
            if spinner is not None:
                spinner.shutdown(timeout_sec=1.0)
            for node in reversed(nodes):
                node.destroy_node()
        rclpy.try_shutdown()
    return 0
