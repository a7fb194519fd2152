"""Runs inside a network namespace (the test's own Watcher cannot see DDS there): prints one JSON line per
interesting event on stdout — /sim/truth neutral changes (and 2 Hz samples), /controller/status mode
changes, /diagnostics entries at WARN or worse — with time.monotonic() (shared by every namespace).
`ns_probe.py call set_mode MODE` / `call estop REARM` makes one service call and prints its answer."""
import json
import sys
import time

import rclpy
from rclpy.node import Node


def emit(**kv):
    print(json.dumps(dict(mono=time.monotonic(), **kv)), flush=True)


def probe() -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    from kite_interfaces.msg import ControllerStatus, SimTruth
    rclpy.init()
    node = Node('ns_probe')
    last = {'neutral': None, 'mode': None, 'sample': 0.0}

    def on_truth(m):
        n = (not m.pulses_engaged or m.pulse_age_s > 0.06 or
             (abs(m.main_pulse_us - 1500) < 0.5 and abs(m.storage_pulse_us - 1500) < 0.5))
        now = time.monotonic()
        if n != last['neutral'] or now - last['sample'] > 0.5:
            last['neutral'], last['sample'] = n, now
            emit(topic='truth', neutral=n, alt=-m.glider_position_m.z, events=m.events, sim_t=m.sim_time_s)

    def on_status(m):
        if m.mode != last['mode']:
            last['mode'] = m.mode
            emit(topic='status', mode=m.mode, limits=m.limit_flags, reason=m.last_transition_reason)

    def on_diag(arr):
        for s in arr.status:
            if s.level[0] >= 1:
                emit(topic='diag', name=s.name, level=s.level[0], message=s.message)
    node.create_subscription(SimTruth, '/sim/truth', on_truth, 10)
    node.create_subscription(ControllerStatus, '/controller/status', on_status, 10)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    emit(topic='probe', started=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass


def call(what: str, arg: str) -> int:
    from kite_interfaces.srv import EStop, SetMode
    rclpy.init()
    node = Node('ns_call')
    srv, name, req = ((SetMode, '/controller/set_mode', SetMode.Request(mode=int(arg), origin='two-host test'))
                      if what == 'set_mode' else
                      (EStop, '/winch_driver/estop', EStop.Request(rearm=arg == '1', origin='two-host test')))
    client = node.create_client(srv, name)
    if not client.wait_for_service(timeout_sec=20.0):
        emit(topic='call', ok=False, reason='no service')
        return 1
    fut = client.call_async(req)
    rclpy.spin_until_future_complete(node, fut, timeout_sec=20.0)
    res = fut.result()
    ok = bool(res and (getattr(res, 'accepted', False) or getattr(res, 'success', False)))
    emit(topic='call', ok=ok, reason=str(getattr(res, 'reason', getattr(res, 'message', ''))))
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(call(sys.argv[2], sys.argv[3]) if sys.argv[1:2] == ['call'] else probe())
