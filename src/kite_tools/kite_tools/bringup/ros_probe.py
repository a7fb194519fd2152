"""The ROS side of `kite up`: see nodes on the graph, drive lifecycle transitions, make the graph safe."""
from __future__ import annotations

import time
from typing import Iterable, List

import rclpy
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions


class GraphProbe:
    def __init__(self, name: str = 'kite_up'):
        if not rclpy.ok():
            # kite up handles SIGINT/SIGTERM itself, to stop the nodes in the safe order.
            rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name)

    def node_names(self) -> List[str]:
        return [n for n, _ns in self.node.get_node_names_and_namespaces()]

    def wait_for_nodes(self, names: Iterable[str], timeout_s: float) -> List[str]:
        """Wait until every name is on the graph; return those still missing at the deadline."""
        wanted = set(names)
        deadline = time.monotonic() + timeout_s
        while True:
            rclpy.spin_once(self.node, timeout_sec=0.05)
            missing = sorted(wanted - set(self.node_names()))
            if not missing or time.monotonic() > deadline:
                return missing

    def lifecycle(self, node_name: str, transition_id: int, timeout_s: float = 10.0) -> bool:
        client = self.node.create_client(ChangeState, f'/{node_name}/change_state')
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                return False
            future = client.call_async(ChangeState.Request(transition=Transition(id=transition_id)))
            rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout_s)
            return bool(future.done() and future.result() and future.result().success)
        finally:
            self.node.destroy_client(client)

    def state(self, node_name: str, timeout_s: float = 5.0) -> int:
        """The node's lifecycle state id (lifecycle_msgs/State), or -1 if it does not answer."""
        from lifecycle_msgs.srv import GetState
        r = self.call(GetState, f'/{node_name}/get_state', GetState.Request(), timeout_s)
        return int(r.current_state.id) if r is not None else -1

    def wait_recorded(self, node_name: str, recorder: str, timeout_s: float) -> List[str]:
        """Wait until `recorder` subscribes to every topic node_name publishes (so a recording has
        the node's first message); returns the topics still not recorded at the deadline."""
        deadline = time.monotonic() + timeout_s
        while True:
            rclpy.spin_once(self.node, timeout_sec=0.05)
            try:
                topics = [t for t, _ in self.node.get_publisher_names_and_types_by_node(node_name, '/')]
            except Exception:  # the node left the graph
                return []
            waiting = [t for t in topics if t not in ('/rosout', '/parameter_events') and not any(
                i.node_name == recorder for i in self.node.get_subscriptions_info_by_topic(t))]
            if not waiting or time.monotonic() > deadline:
                return waiting

    def configure_and_activate(self, node_name: str, timeout_s: float = 15.0,
                               before_activate=None, before_configure=None) -> bool:
        """Bring a lifecycle node to active from wherever it is (a node may autostart itself).
        before_configure / before_activate: called once, before that transition (if this call makes it)."""
        from lifecycle_msgs.msg import State
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            now = self.state(node_name, max(0.5, deadline - time.monotonic()))
            if now == State.PRIMARY_STATE_ACTIVE:
                return True
            if now == State.PRIMARY_STATE_UNCONFIGURED:
                if before_configure is not None:
                    before_configure()
                    before_configure = None
                self.lifecycle(node_name, Transition.TRANSITION_CONFIGURE, timeout_s)
            elif now == State.PRIMARY_STATE_INACTIVE:
                if before_activate is not None:
                    before_activate()
                    before_activate = None
                self.lifecycle(node_name, Transition.TRANSITION_ACTIVATE, timeout_s)
            elif now in (-1, State.PRIMARY_STATE_FINALIZED):
                return False
            else:  # a transition in progress
                time.sleep(0.05)
        return False

    def call(self, srv_type, name: str, request, timeout_s: float = 2.0):
        """Call a service; None if it is not there or does not answer within timeout_s."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                return None
            future = client.call_async(request)
            rclpy.spin_until_future_complete(self.node, future, timeout_sec=timeout_s)
            return future.result() if future.done() else None
        finally:
            self.node.destroy_client(client)

    def make_safe(self, origin: str, controller: bool = True, driver: bool = True) -> List[str]:
        """Controller to STOP, driver e-stop (neutral, latched); returns what happened, for the log."""
        from kite_interfaces.msg import ControllerStatus
        from kite_interfaces.srv import EStop, SetMode
        done = []
        if controller:
            r = self.call(SetMode, '/controller/set_mode', SetMode.Request(mode=ControllerStatus.MODE_STOP,
                                                                           origin=origin))
            done.append('controller STOP: ' + (f'{"accepted" if r.accepted else "refused"} ({r.reason})'
                                               if r is not None else 'no answer'))
        if driver:
            r = self.call(EStop, '/winch_driver/estop', EStop.Request(rearm=False, origin=origin))
            done.append('driver e-stop: ' + (f'{"done" if r.success else "failed"} ({r.message})'
                                             if r is not None else 'no answer'))
        return done

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()
