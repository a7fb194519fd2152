"""The simulated graph as separate processes (sim, driver, estimator, controller, bridge, recorder),
started with tests/helpers/procs.py rather than `kite up`: `kite up` tears the whole graph down
when a required node dies, and here we want to see what the survivors do on their own."""
from __future__ import annotations

import math
import os
import signal
import time
from typing import Dict, List, Optional

from helpers.procs import Proc, free_udp_port, start_node
from helpers.ros import Watcher

NEUTRAL_US = 1500.0


def neutral(truth) -> bool:
    """What the Sabertooth sees: both pulses at 1500 us, disengaged, or no pulses at all (its timeout)."""
    if truth is None:
        return False
    if not truth.pulses_engaged or truth.pulse_age_s > 0.06:
        return True
    return abs(truth.main_pulse_us - NEUTRAL_US) < 0.5 and abs(truth.storage_pulse_us - NEUTRAL_US) < 0.5


def altitude_m(truth) -> float:
    return -truth.glider_position_m.z       # NED: down is positive


class Graph:
    """Start with Graph(tmp_path).start(); .w is a Watcher on the topics the checks need."""

    NODES = ('sim', 'winch_driver', 'estimator', 'controller', 'mavlink_bridge', 'recorder')

    def __init__(self, bag_dir: str, scenario: str = 'baseline', controller_args=(), record=True,
                 env: Optional[dict] = None, driver_args=()):
        self.bag_dir = bag_dir
        self.port = free_udp_port()
        self.scenario = scenario
        self.controller_args = list(controller_args)
        self.driver_args = list(driver_args)
        self.record = record
        self.env = env
        self.procs: Dict[str, Proc] = {}
        self.w: Optional[Watcher] = None

    def args(self, name: str) -> List[str]:
        p = lambda k, v: ['-p', f'{k}:={v}']      # noqa: E731
        if name == 'sim':
            return p('scenario', self.scenario) + p('start_airborne', 'true') + \
                p('mavlink_url', f'udpout:127.0.0.1:{self.port}')
        if name == 'winch_driver':
            return p('backend', 'sim') + self.driver_args
        if name == 'controller':
            return p('start_mode', 'auto') + self.controller_args
        if name == 'mavlink_bridge':
            return p('fcu_url', f'udpin:127.0.0.1:{self.port}')
        if name == 'recorder':
            return p('output_dir', self.bag_dir) + p('bag_name', 'bag') + p('nice', 0)
        return []

    def start_one(self, name: str) -> Proc:
        pkg = {'sim': 'kite_sim', 'winch_driver': 'kite_winch_driver'}.get(name, 'kite_control')
        proc = start_node(pkg, name, *self.args(name), env=self.env)
        self.procs[name] = proc
        return proc

    def start(self, watcher_name: str = 'reliability_watcher') -> 'Graph':
        from diagnostic_msgs.msg import DiagnosticArray

        from kite_common.qos import LATCHED
        from kite_interfaces.msg import ControllerStatus, LinkStatus, SimTruth, WinchSensors
        order = list(self.NODES) if self.record else [n for n in self.NODES if n != 'recorder']
        if self.record:                            # first, so it sees every topic appear
            order = ['recorder'] + [n for n in order if n != 'recorder']
        self.w = Watcher(watcher_name)
        self.w.subscribe(SimTruth, '/sim/truth', keep=20000)
        self.w.subscribe(ControllerStatus, '/controller/status', keep=2000)
        self.w.subscribe(DiagnosticArray, '/diagnostics', keep=5000)
        self.w.subscribe(WinchSensors, '/winch/sensors', keep=5000)
        self.w.subscribe(LinkStatus, '/glider/link', qos=LATCHED, keep=200)
        for name in order:
            self.start_one(name)
        return self

    def wait_cycling(self, timeout_s: float = 180.0, phase: Optional[int] = None, settle_s: float = 1.0):
        """Wait for AUTO (in `phase` if given) with the driver healthy (fault_flags 0) and the pulses off neutral
        for `settle_s`: the graph is really driving the winch, not just saying AUTO."""
        from kite_interfaces.msg import ControllerStatus as CS
        since = [None]

        def ok():
            st, ws, tr = self.w.last('/controller/status'), self.w.last('/winch/sensors'), self.truth()
            good = (st is not None and st.mode == CS.MODE_AUTO and (phase is None or st.phase == phase)
                    and ws is not None and ws.fault_flags == 0 and tr is not None and not neutral(tr))
            if not good:
                since[0] = None
                return False
            since[0] = since[0] or time.monotonic()
            return time.monotonic() - since[0] >= settle_s
        assert self.w.wait_for(ok, timeout_s), (self.w.last('/controller/status'), self.w.last('/winch/sensors'),
                                                self.logs())
        return self.w.last('/controller/status')

    def truth(self):
        return self.w.last('/sim/truth')

    def wait_neutral(self, since: float, timeout_s: float = 10.0) -> Optional[float]:
        """Monotonic time of the first /sim/truth arriving after `since` that shows neutral, or None."""
        found: List[float] = []

        def pred():
            with self.w._lock:
                msgs, arr = self.w.messages['/sim/truth'], self.w.arrivals['/sim/truth']
                for m, t in zip(msgs, arr, strict=True):
                    if t >= since and neutral(m):
                        found.append(t)
                        return True
            return False
        return found[0] if self.w.wait_for(pred, timeout_s) else None

    def truth_since(self, since: float) -> list:
        with self.w._lock:
            pairs = zip(self.w.messages['/sim/truth'], self.w.arrivals['/sim/truth'], strict=True)
            return [m for m, t in pairs if t >= since]

    def min_altitude_since(self, since: float) -> float:
        alts = [altitude_m(m) for m in self.truth_since(since)]
        return min(alts) if alts else math.nan

    def crashed_since(self, since: float) -> bool:
        from kite_interfaces.msg import SimTruth
        return any(m.events & SimTruth.EVENT_CRASH for m in self.truth_since(since))

    def wait_diag(self, name_part: str, text_part: str, since_wall: float, timeout_s: float = 10.0,
                  min_level: int = 1):
        """A /diagnostics status whose name contains name_part and whose message or values contain text_part."""
        def match(arr):
            if arr.header.stamp.sec + arr.header.stamp.nanosec * 1e-9 < since_wall - 0.5:
                return False
            for s in arr.status:
                blob = s.message + ' ' + ' '.join(f'{kv.key}={kv.value}' for kv in s.values)
                if name_part in s.name and text_part.lower() in blob.lower() and s.level[0] >= min_level:
                    return True
            return False
        return self.w.wait_for_message('/diagnostics', timeout_s, where=match)

    def kill(self, name: str, sig: int = signal.SIGKILL) -> float:
        proc = self.procs[name]
        t = time.monotonic()
        os.killpg(proc.pid, sig)
        proc.wait(10)
        return t

    def fault(self, bit: int, active: bool = True, value: float = 0.0, duration_s: float = 0.0):
        from kite_interfaces.srv import SimFault
        return self.w.call(SimFault, '/sim/inject_fault',
                           SimFault.Request(fault=bit, active=active, value=value, duration_s=duration_s), 10.0)

    def set_mode(self, mode: int, origin: str = 'reliability test'):
        from kite_interfaces.srv import SetMode
        return self.w.call(SetMode, '/controller/set_mode', SetMode.Request(mode=mode, origin=origin), 10.0)

    def estop(self, rearm: bool):
        from kite_interfaces.srv import EStop
        return self.w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=rearm, origin='reliability test'), 10.0)

    def logs(self, tail: int = 2500) -> str:
        return '\n'.join(f'--- {n} ({"alive" if p.alive() else "dead"}):\n' + p.output()[-tail:]
                         for n, p in self.procs.items())

    def stop(self) -> Dict[str, Optional[int]]:
        """Safe order: controller, driver, the rest, the recorder last (it records the shutdown)."""
        rcs = {}
        names = ['controller', 'winch_driver'] + [n for n in self.procs if n not in ('controller', 'winch_driver',
                                                                                     'recorder')] + ['recorder']
        for n in names:
            if n in self.procs:
                rcs[n] = self.procs[n].stop(10.0)
        if self.w:
            self.w.close()
            self.w = None
        return rcs

    def bag_path(self) -> str:
        return os.path.join(self.bag_dir, 'bag')
