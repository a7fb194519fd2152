"""An rclpy node inside the test process, to watch topics, call services and wait with deadlines."""
from __future__ import annotations

import threading
import time
from collections import defaultdict
from typing import Any, Callable, Dict, List, Optional

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

# services whose request can be sent twice with the effect of once (see Watcher.call)
SAFE_TO_REPEAT = {'GetParameters', 'SetParameters', 'ListParameters', 'DescribeParameters', 'GetState'}
RESEND_S = 4.0


class Watcher:
    """Spins a node in a background thread; records messages per topic with their arrival time."""

    def __init__(self, name: str = 'test_watcher'):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.messages: Dict[str, List[Any]] = defaultdict(list)
        self.arrivals: Dict[str, List[float]] = defaultdict(list)
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._running = True
        self._thread.start()

    def _spin(self) -> None:
        while self._running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.02)

    def subscribe(self, msg_type, topic: str, qos: Optional[QoSProfile] = None, keep: int = 100000) -> None:
        def cb(msg, topic=topic):
            with self._lock:
                self.messages[topic].append(msg)
                self.arrivals[topic].append(time.monotonic())
                if len(self.messages[topic]) > keep:
                    del self.messages[topic][0]
                    del self.arrivals[topic][0]
        self.node.create_subscription(msg_type, topic, cb, qos or 10)

    def last(self, topic: str):
        with self._lock:
            return self.messages[topic][-1] if self.messages[topic] else None

    def count(self, topic: str) -> int:
        with self._lock:
            return len(self.messages[topic])

    def wait_for(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.01)
        return predicate()

    def wait_for_message(self, topic: str, timeout_s: float, where: Callable[[Any], bool] = lambda m: True):
        found = []

        def pred():
            with self._lock:
                for m in reversed(self.messages[topic]):
                    if where(m):
                        found.append(m)
                        return True
            return False
        return found[0] if self.wait_for(pred, timeout_s) else None

    def wait_for_node(self, name: str, timeout_s: float) -> bool:
        return self.wait_for(lambda: name in [n for n, _ in self.node.get_node_names_and_namespaces()],
                             timeout_s)

    def endpoints(self, *topics: str) -> str:
        """Who publishes and subscribes each topic, as this node has discovered them (for failure messages)."""
        def names(infos):
            return ','.join(sorted(i.node_name for i in infos)) or 'none'
        return '; '.join(f'{t}: pub {names(self.node.get_publishers_info_by_topic(t))} / sub '
                         f'{names(self.node.get_subscriptions_info_by_topic(t))}' for t in topics)

    def call(self, srv_type, name: str, request, timeout_s: float = 5.0):
        """Calls name and waits for the answer. A read or a parameter set (repeating it changes
        nothing) is sent again every RESEND_S: wait_for_service says the client has discovered the
        server, not that the server's response writer has matched the client's reader, and Fast DDS
        drops a response it cannot deliver yet (on a loaded machine discovery lags by seconds)."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise TimeoutError(f'service {name} not available within {timeout_s} s')
            resend_s = RESEND_S if srv_type.__name__ in SAFE_TO_REPEAT else timeout_s
            deadline = time.monotonic() + timeout_s
            while True:
                future = client.call_async(request)
                if self.wait_for(future.done, min(resend_s, max(0.0, deadline - time.monotonic()))):
                    return future.result()
                client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    raise TimeoutError(f'service {name} did not answer within {timeout_s} s')
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self._running = False
        self._thread.join(2)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)
