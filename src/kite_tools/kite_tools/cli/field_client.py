"""The graph as kite calibrate and kite preflight see it (rclpy): the winch driver's state, parameters,
diagnostics and services (jog, set_cable_length, lifecycle), /winch/sensors, the autopilot's link and state.
A node spun on a thread of its own, so that messages keep arriving while a service call is waited for;
every wait has a deadline.
"""
from __future__ import annotations

import threading
import time
from typing import Any, Dict, Iterable, Optional

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data

from kite_common.qos import LATCHED, STREAM
from kite_interfaces.msg import GliderState, LinkStatus, WinchSensors
from kite_interfaces.srv import Jog, SetCableLength

DRIVER = '/winch_driver'


def as_dict(msg) -> Dict[str, Any]:
    """A message's plain fields (nested ones skipped)."""
    return {k: getattr(msg, k) for k in msg.get_fields_and_field_types() if isinstance(getattr(msg, k),
                                                                                       (bool, int, float, str))}


class FieldClient:
    def __init__(self, name: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, args=[])
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.latest: Dict[str, Any] = {}
        self.driver_diag: Optional[Dict[str, Any]] = None
        self._lock = threading.Lock()
        n = self.node
        n.create_subscription(WinchSensors, '/winch/sensors', lambda m: self._keep('sensors', m), STREAM)
        n.create_subscription(LinkStatus, '/glider/link', lambda m: self._keep('link', m), LATCHED)
        n.create_subscription(GliderState, '/glider/state', lambda m: self._keep('glider', m), qos_profile_sensor_data)
        n.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self._running and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _keep(self, key: str, msg) -> None:
        with self._lock:
            self.latest[key] = msg

    def _on_diag(self, arr: DiagnosticArray) -> None:
        for s in arr.status:
            if s.name == DRIVER:
                d = {'level': int.from_bytes(s.level, 'little') if isinstance(s.level, bytes) else int(s.level),
                     'message': s.message, 'values': {kv.key: kv.value for kv in s.values}, 't': time.monotonic()}
                with self._lock:
                    self.driver_diag = d

    def get(self, key: str):
        with self._lock:
            return self.latest.get(key)

    def wait_for(self, predicate, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            time.sleep(0.02)
        return bool(predicate())

    def fresh_diag(self, timeout_s: float = 3.0) -> Optional[Dict[str, Any]]:
        """The driver's next /diagnostics entry (it publishes at 1 Hz and on every change)."""
        t0 = time.monotonic()
        self.wait_for(lambda: self.driver_diag is not None and self.driver_diag['t'] > t0, timeout_s)
        return self.driver_diag

    def call(self, srv_type, name: str, request, timeout_s: float = 5.0):
        """A service's answer, or None if it is not there or does not answer in time."""
        client = self.node.create_client(srv_type, name)
        try:
            if not client.wait_for_service(timeout_sec=min(timeout_s, 5.0)):
                return None
            future = client.call_async(request)
            self.wait_for(future.done, timeout_s)
            return future.result() if future.done() else None
        finally:
            self.node.destroy_client(client)

    # ---- the driver ----------------------------------------------------------------------------------
    def driver_state(self, timeout_s: float = 5.0) -> str:
        r = self.call(GetState, f'{DRIVER}/get_state', GetState.Request(), timeout_s)
        return r.current_state.label if r is not None else ''

    def lifecycle(self, transition_id: int, timeout_s: float = 15.0) -> bool:
        r = self.call(ChangeState, f'{DRIVER}/change_state',
                      ChangeState.Request(transition=Transition(id=transition_id)), timeout_s)
        return bool(r is not None and r.success)

    def params(self, names: Iterable[str]) -> Dict[str, Any]:
        names = list(names)
        r = self.call(GetParameters, f'{DRIVER}/get_parameters', GetParameters.Request(names=names))
        if r is None:
            return {}
        return {n: Parameter.from_parameter_msg(_named(n, v)).value for n, v in zip(names, r.values, strict=True)}

    def set_params(self, values: Dict[str, Any]) -> Dict[str, str]:
        """Set driver parameters; returns name -> why refused (empty: all taken)."""
        msgs = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        r = self.call(SetParameters, f'{DRIVER}/set_parameters', SetParameters.Request(parameters=msgs))
        if r is None:
            return {k: 'the driver did not answer' for k in values}
        return {k: res.reason for k, res in zip(values, r.results, strict=True) if not res.successful}

    def jog(self, main_v: float, storage_v: float, duration_s: float, check: bool, origin: str):
        req = Jog.Request(main_voltage_v=float(main_v), storage_voltage_v=float(storage_v),
                          duration_s=float(duration_s), check_polarity=check, origin=origin)
        return self.call(Jog, f'{DRIVER}/jog', req, timeout_s=duration_s + 10.0)

    def set_cable_length(self, length_m: float, confirm: bool, origin: str):
        req = SetCableLength.Request(length_m=float(length_m), confirm=confirm, origin=origin)
        return self.call(SetCableLength, f'{DRIVER}/set_cable_length', req)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _named(name: str, value):
    from rcl_interfaces.msg import Parameter as ParameterMsg
    return ParameterMsg(name=name, value=value)
