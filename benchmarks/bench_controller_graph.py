"""Controller safety and the full graph.

1. Normal episodes (headless `kite_tools.batch.run`, AUTO and ADAPTIVE): how long the estimated tension
   stays below tension_margin_n, and how long the glider's airspeed stays below the stall detector's
   threshold, in runs with no fault. The cable-break and stall detectors (control/supervision.py) must
   wait longer than the longest of these. Also the peak true main current (the driver trips at 29 A).
2. The full graph as processes (sim, winch_driver with the sim backend, estimator, controller,
   mavlink_bridge), controller in AUTO: sensor-to-command latency p50/p99 (command time minus the sensor
   stamp of the /winch/state it used, from the controller's /diagnostics over its last window) and the
   achieved control rate at control_rate_hz 50 and 100, with SCHED_FIFO in driver/controller/estimator.

Writes docs/benchmarks/controller_graph.json. Run from the repo root with env.sh sourced:
    python benchmarks/bench_controller_graph.py [--episodes-only | --latency-only] [--duration S]
Measurements: run under `flock /tmp/kite-measure.lock`; the load average is recorded before and after.
"""
from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import time

from kite_tools.batch import run

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, '..', 'docs', 'benchmarks', 'controller_graph.json')
AIRSPEEDS = (15.0, 12.0, 10.0)   # candidate stall thresholds, m/s (the thesis's aero model: 15 m/s and up)
CYCLING = (4, 5)          # MODE_AUTO, MODE_ADAPTIVE
RUNS = [  # scenario, overrides (no fault in any of them)
    ('thesis-6.2', []), ('thesis-6.4c', []), ('thesis-6.5b', []), ('thesis-6.5e', []),
    ('thesis-6.4c', ['controller.cycle.cable_min_m=95', 'controller.cycle.cable_max_m=115']),
      # the full-graph test's relay
    ('thesis-6.4c', ['controller.mode=adaptive', 'wind.speed_mps=20']),
    ('thesis-6.4c', ['controller.mode=adaptive', 'wind.speed_mps=22']),
    ('thesis-6.4c', ['controller.mode=adaptive', 'wind.speed_mps=25']),
    ('thesis-6.4c', ['controller.mode=adaptive', 'wind.speed_mps=28']),
]


def _episodes(t, flag, active):
    """Lengths (s) of the runs of consecutive samples where flag and active hold."""
    out, start = [], None
    for k in range(len(t)):
        if flag[k] and active[k]:
            start = t[k] if start is None else start
        elif start is not None:
            out.append(t[k] - start)
            start = None
    if start is not None:
        out.append(t[-1] - start)
    return out


def _break_clock_longest(t, tension, active, settings) -> float:
    """Longest run of supervision.py's cable-break clock over a trace (what cable_break_time_s must exceed)."""
    from types import SimpleNamespace

    from kite_control.control.supervision import Supervision
    sup, longest = Supervision(settings), 0.0
    for tk, x, on in zip(t, tension, active, strict=True):
        sup.update(tk, SimpleNamespace(valid=True, tension_n=x), None, on)
        if sup._low_since is not None:
            longest = max(longest, tk - sup._low_since)
    return longest


def _counting_detections():
    """Wrap PhaseMachine.update to count control steps with the stall / cable-break flags (false alarms here)."""
    from kite_control.control import limits as L
    from kite_control.control import phases as P
    counts = {'stall_steps': 0, 'cable_break_steps': 0}
    original = P.PhaseMachine.update

    def update(self, *a, **k):
        d = original(self, *a, **k)
        counts['stall_steps'] += bool(self.limit_flags & L.LIMIT_STALL)
        counts['cable_break_steps'] += bool(self.limit_flags & L.LIMIT_CABLE_BREAK)
        return d
    P.PhaseMachine.update = update
    return counts, lambda: setattr(P.PhaseMachine, 'update', original)


def episodes(duration_s: float) -> list:
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings()
    rows = []
    for scenario, overrides in RUNS:
        t0 = time.perf_counter()
        counts, undo = _counting_detections()
        try:
            r = run(scenario, duration_s, overrides, keep_trace=True)
        finally:
            undo()
        tr = r.trace
        active = [m in CYCLING for m in tr['mode']]
        low_t = _episodes(tr['t'], [x < s.limits.tension_margin_n for x in tr['est_tension']], active)
        slow = {v: _episodes(tr['t'], [x < v for x in tr['airspeed']], active) for v in AIRSPEEDS}
        rows.append({
            'scenario': scenario, 'overrides': overrides, 'duration_s': duration_s,
            'cycles': r.summary.get('cycles'), 'mean_elec_power_w': r.summary.get('mean_elec_power_w'),
            'final_mode': r.summary.get('final_mode'), 'last_reason': r.summary.get('last_transition_reason'),
            'low_tension_episodes': len(low_t), 'low_tension_longest_s': round(max(low_t, default=0.0), 2),
            'cable_break_clock_longest_s': round(_break_clock_longest(tr['t'], tr['est_tension'], active, s), 2),
            'cable_break_time_s': s.reactions.cable_break_time_s, 'stall_flag_steps': counts['stall_steps'],
            'cable_break_flag_steps': counts['cable_break_steps'],
            'low_airspeed_longest_s': {f'below_{v:g}_mps': round(max(e, default=0.0), 2) for v, e in slow.items()},
            'min_airspeed_mps': round(min((a for a, on in zip(tr['airspeed'], active, strict=True) if on),
                                          default=float('nan')), 2),
            'max_true_main_current_a': round(max((abs(i) for i in tr['main_i']), default=0.0), 2),
            'samples_above_29a': sum(abs(i) > 29.0 for i in tr['main_i']),
            'wall_s': round(time.perf_counter() - t0, 1)})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def latency(rate_hz: float, window_s: float = 20.0) -> dict:
    """Full graph; wait for AUTO, then a window of window_s in AUTO; the controller's diagnostics after it."""
    sys.path.insert(0, os.path.join(HERE, '..', 'tests'))
    os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from diagnostic_msgs.msg import DiagnosticArray

    from kite_interfaces.msg import ControllerStatus

    from helpers.procs import start_node
    from helpers.ros import Watcher
    port = _free_udp_port()
    procs = [start_node('kite_sim', 'sim', '-p', 'scenario:=thesis-6.4c', '-p', 'start_airborne:=true',
                        '-p', f'mavlink_url:=udpout:127.0.0.1:{port}'),
             start_node('kite_winch_driver', 'winch_driver', '-p', 'backend:=sim'),
             start_node('kite_control', 'estimator', '-p', 'estimator:=lag', '-p', 'winch.gear_ratio:=2.0'),
             start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}'),
             start_node('kite_control', 'controller', '-p', 'start_mode:=auto', '-p', 'winch.gear_ratio:=2.0',
                        '-p', 'cycle.cable_min_m:=95.0', '-p', 'cycle.cable_max_m:=115.0', '-p',
                        'cycle.deploy_current_a:=20.0',
                        '-p', 'cycle.retrieve_current_a:=3.0', '-p', 'cycle.pitch_retrieve_rad:=-0.0524',
                        '-p', 'cycle.storage_current_a:=0.0', '-p', f'control_rate_hz:={rate_hz}',
                        '-p', f'timing_window_s:={window_s}')]
    w = Watcher('bench_controller_graph')
    load0 = os.getloadavg()[0]
    out = {'control_rate_hz_set': rate_hz, 'window_s': window_s, 'load_average_before': round(load0, 2)}
    try:
        w.subscribe(DiagnosticArray, '/diagnostics')
        w.subscribe(ControllerStatus, '/controller/status', keep=100000)
        auto = w.wait_for_message('/controller/status', 90.0, where=lambda m: m.mode == ControllerStatus.MODE_AUTO)
        if auto is None:
            out['error'] = 'controller never reached AUTO'
            return out
        t_auto = time.monotonic()
        # the window: window_s of AUTO (status messages are checked after it); then the next diagnostics
        w.wait_for(lambda: time.monotonic() - t_auto >= window_s
                   or w.last('/controller/status').mode != ControllerStatus.MODE_AUTO, window_s + 30.0)
        t_end = time.monotonic()
        found = w.wait_for_message('/diagnostics', 10.0, where=lambda m: any(
            st.name.endswith('controller') and any(kv.key == 'latency_p99_ms' for kv in st.values)
            for st in m.status))
        with w._lock:
            modes = [m.mode_name for m, a in zip(w.messages['/controller/status'], w.arrivals['/controller/status'],
                                                 strict=True) if t_auto <= a <= t_end]
        out['modes_in_window'] = sorted(set(modes))
        out['window_measured_s'] = round(t_end - t_auto, 2)
        if found is None:
            out['error'] = 'no controller diagnostics with latency'
            return out
        st = next(st for st in found.status if st.name.endswith('controller'))
        vals = {kv.key: kv.value for kv in st.values}
        out.update({'latency_p50_ms': float(vals['latency_p50_ms']), 'latency_p99_ms': float(vals['latency_p99_ms']),
                    'control_rate_hz_achieved': float(vals.get('control_rate_hz', 'nan')),
                    'latency_samples': int(vals.get('latency_samples', 0)), 'mode_at_read': vals.get('mode'),
                    'scheduling': vals.get('scheduling')})
        return out
    finally:
        out['load_average_after'] = round(os.getloadavg()[0], 2)
        w.close()
        for p in reversed(procs):
            p.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=150.0, help='simulated seconds per batch run')
    ap.add_argument('--episodes-only', action='store_true')
    ap.add_argument('--latency-only', action='store_true')
    ap.add_argument('--out', default=OUT)
    a = ap.parse_args()
    data = {}
    if os.path.exists(a.out):
        with open(a.out) as f:
            data = json.load(f)
    data['host'] = {'cpus': os.cpu_count(), 'when_utc': time.strftime('%Y-%m-%d %H:%M', time.gmtime())}
    if not a.latency_only:
        data['episodes'] = episodes(a.duration)
        data['episodes_load_average'] = round(os.getloadavg()[0], 2)
    if not a.episodes_only:
        data['latency'] = [latency(50.0), latency(100.0)]
        for row in data['latency']:
            print(json.dumps(row), flush=True)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, 'w') as f:
        json.dump(data, f, indent=1)
    print('wrote', os.path.relpath(a.out))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
