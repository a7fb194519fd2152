"""Controller benchmark: ADAPTIVE against AUTO at 18, 20, 22, 25 and 28 m/s (gear 2, the thesis-6.4c settings
for AUTO), ADAPTIVE at AUTO's relay lengths, and both at 22 and 25 m/s with the motor's 12.5 A continuous
limit on (600 s).

Then the full graph as processes (sim, driver, estimator, controller) at control_rate_hz 50 and 100:
the controller's own sensor-to-command latency (p50, p99: command time minus the sensor stamp of the
/winch/state it used) and its achieved rate, read from its /diagnostics, and the same path on the wire as
an outside subscriber sees it (benchmarks/latency_probe.py: receive time minus WinchCommand.source_stamp).

Writes docs/benchmarks/controller.json (Table 6.4 is benchmarks/bench_table64.py).
Run from the repo root with env.sh sourced:
    python benchmarks/bench_controller.py [--duration S] [--jobs N] [--estimators lag,kalman]
    python benchmarks/bench_controller.py --latency-only      (merges the latency figures in)
Each sweep run is a headless kite_tools.batch.run (deterministic for the scenario's seeds).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor

from kite_tools.batch import run

WINDS = (18, 20, 22, 25, 28)
KEYS = ('cycles', 'mean_mech_power_w', 'mean_elec_power_w', 'efficiency', 'cycle_duration_s', 'min_tension_n',
        'crashed', 'stalled', 'slack', 'slack_time_s', 'aero_out_of_range_s', 'max_alpha_deg', 'cable_min_m',
        'cable_max_m', 'realtime_factor', 'final_mode', 'speed_rms_error_mps', 'tension_rms_error_n',
        'speed_delay_s', 'main_current_rms_a')
RATED_WINDS = (22, 25)      # both cycles with the motor's 12.5 A continuous (I^2 t) limit on, 600 s
RATED_S = 600.0


def _one(job):
    scenario, duration, overrides = job
    t0 = time.perf_counter()
    s = run(scenario, duration, overrides).summary
    out = {k: s.get(k) for k in KEYS}
    from kite_sim.scenario import load_scenario
    out['sim_step_s'] = load_scenario(scenario, list(overrides)).raw['sim']['step_s']
    out.update(scenario=scenario, overrides=list(overrides), wall_s=time.perf_counter() - t0)
    return out


def latency(rate_hz: float, seconds: float = 20.0, composed: bool = False) -> dict:
    """Full graph for `seconds`; the controller's diagnostics values at the end. composed: the estimator and the
    controller in one process (the estimator_controller executable) instead of one each."""
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))
    os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from diagnostic_msgs.msg import DiagnosticArray

    from helpers.procs import free_udp_port, start_node
    from helpers.ros import Watcher
    # the 5-cycle full-graph test's winch (tests/controller/test_full_graph.py): thesis-6.4c at gear 2, no storage
    # drum, a 95-115 m relay at the thesis's default set-points; with the bridge, so the glider flies AUTO's pitch
    # set-points (without it the autopilot holds its start pitch through the reel-in and the turn trips 29 A).
    # With the node defaults (gear 3.43, storage 4 A) the thesis scenarios trip the driver within seconds
    # (storage overspeed: they have no drum) and the figures would be FAULT's.
    gear, port = '2.0', free_udp_port()
    # from 80 m, as the test: the held start at 100 m meets the first turn at 4.2 m/s and snaps past the 29 A trip
    procs = [start_node('kite_sim', 'sim', '-p', 'scenario:=thesis-6.4c', '-p', 'start_airborne:=true',
                        '-p', "set:=['glider.airborne_length_m=80']", '-p', f'mavlink_url:=udpout:127.0.0.1:{port}'),
             start_node('kite_winch_driver', 'winch_driver', '-p', 'backend:=sim'),
             start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}')]
    control = ['-p', 'start_mode:=auto', '-p', f'control_rate_hz:={rate_hz}', '-p', f'winch.gear_ratio:={gear}',
               '-p', 'cycle.cable_min_m:=95.0', '-p', 'cycle.cable_max_m:=115.0',
               '-p', 'cycle.deploy_current_a:=20.0', '-p', 'cycle.retrieve_current_a:=5.0',
               '-p', 'cycle.pitch_deploy_rad:=0.349', '-p', 'cycle.pitch_retrieve_rad:=0.01745',
               '-p', 'cycle.storage_current_a:=0.0']
    if composed:    # one process, parameters to both nodes (none of these is declared by both but the winch's)
        procs.append(start_node('kite_control', 'estimator_controller', '-p', 'estimator:=lag', *control))
    else:
        procs += [start_node('kite_control', 'estimator', '-p', 'estimator:=lag', '-p', f'winch.gear_ratio:={gear}'),
                  start_node('kite_control', 'controller', *control)]
    w = Watcher('bench_controller')
    try:
        w.subscribe(DiagnosticArray, '/diagnostics')
        w.wait_for_node('controller', 60.0)
        probe = subprocess.run([sys.executable, os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                             'latency_probe.py'), '--seconds', str(seconds)],
                               capture_output=True, text=True, timeout=seconds + 60.0)
        wire = json.loads(probe.stdout.strip().splitlines()[-1]) if probe.stdout.strip() else {'probe': probe.stderr}
        found = w.wait_for_message('/diagnostics', 10.0, where=lambda m: any(
            st.name.endswith('controller') and any(kv.key == 'latency_p99_ms' for kv in st.values)
            for st in m.status))
        if found is None:
            return {'control_rate_hz_set': rate_hz, 'error': 'no controller diagnostics with latency'}
        st = next(st for st in found.status if st.name.endswith('controller'))
        vals = {kv.key: kv.value for kv in st.values}
        return {'control_rate_hz_set': rate_hz, 'window_s': seconds,
                'latency_p50_ms': float(vals['latency_p50_ms']), 'latency_p99_ms': float(vals['latency_p99_ms']),
                'control_rate_hz_achieved': float(vals.get('control_rate_hz', 'nan')), 'mode': vals.get('mode'),
                'wire': wire, 'load_average': os.getloadavg(), 'controller_status': st.message,
                'composed': composed}
    finally:
        w.close()
        for p in reversed(procs):
            p.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=300.0)
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--estimators', default='lag,kalman')
    ap.add_argument('--out', default='docs/benchmarks/controller.json')
    ap.add_argument('--latency-only', action='store_true', help='only the full-graph latency, merged into --out')
    ap.add_argument('--no-latency', action='store_true')
    ap.add_argument('--composed', action='store_true',
                    help='the estimator and the controller in one process (estimator_controller)')
    ap.add_argument('--compare', type=int, default=0, metavar='ROUNDS',
                    help='with --latency-only: ROUNDS of separate and composed graphs, alternating, into '
                         '"latency_compare" (the "latency" figures untouched)')
    a = ap.parse_args()
    if a.latency_only and a.compare:
        doc = json.load(open(a.out, encoding='utf-8')) if os.path.exists(a.out) else {}
        runs = [latency(r, composed=c) for _ in range(a.compare) for r in (50.0, 100.0) for c in (False, True)]
        doc['latency_compare'] = {'runs': runs, 'load_average': os.getloadavg(), 'rounds': a.compare,
                                  'time': time.strftime('%Y-%m-%d %H:%M:%S')}
        with open(a.out, 'w', encoding='utf-8') as f:
            json.dump(doc, f, indent=1, default=str)
        for r in runs:
            wire = r.get('wire', {})
            print(r['control_rate_hz_set'], 'composed' if r.get('composed') else 'separate',
                  {k: wire.get(k) for k in ('first_use_p50_ms', 'first_use_p99_ms', 'wire_p99_ms')}, r.get('error', ''))
        return 0
    if a.latency_only:
        doc = json.load(open(a.out, encoding='utf-8')) if os.path.exists(a.out) else {}
        doc['latency'] = [latency(r, composed=a.composed) for r in (50.0, 100.0)]
        doc['latency_load_average'] = os.getloadavg()
        with open(a.out, 'w', encoding='utf-8') as f:
            json.dump(doc, f, indent=1, default=str)
        print(json.dumps(doc['latency'], indent=1))
        return 0
    ests = [e for e in a.estimators.split(',') if e]
    jobs = []
    for est in ests:
        for w in WINDS:
            for mode in ('auto', 'adaptive'):
                jobs.append(('thesis-6.4c', a.duration, [f'wind.speed_mps={w}', f'controller.mode={mode}',
                                                         f'estimator={est}']))
    # ADAPTIVE at AUTO's own relay lengths (80-160 m): what the longer reel-out contributes
    same_relay = [('thesis-6.4c', a.duration, [f'wind.speed_mps={w}', 'controller.mode=adaptive',
                                               'controller.adaptive.cable_max_m=0', 'estimator=lag']) for w in WINDS]
    # is the reel-in spoiler still needed? (the thesis's Chapter 7 finds shaped trajectories need none)
    no_spoiler = [('thesis-6.4c', a.duration, [f'wind.speed_mps={w}', 'controller.mode=adaptive',
                                               'controller.spoiler.fraction=0', 'estimator=lag'])
                  for w in WINDS]
    # within the motor's rating: the thesis scenarios switch the rms limit off (main_current_cont_a 29)
    rated = [('thesis-6.4c', RATED_S, [f'wind.speed_mps={w}', f'controller.mode={mode}',
                                       'controller.limits.main_current_cont_a=12.5', 'estimator=lag'])
             for w in RATED_WINDS for mode in ('auto', 'adaptive')]
    t0 = time.perf_counter()
    load_before = os.getloadavg()
    with ProcessPoolExecutor(a.jobs) as ex:
        rest = list(ex.map(_one, jobs))
        same = list(ex.map(_one, same_relay))
        bare = list(ex.map(_one, no_spoiler))
        rated_rows = list(ex.map(_one, rated))
    sweep = []
    i = 0
    for est in ests:
        for w in WINDS:
            auto, adaptive = rest[i], rest[i + 1]
            i += 2
            pa, pd = auto['mean_elec_power_w'], adaptive['mean_elec_power_w']
            sweep.append({'estimator': est, 'wind_mps': w, 'auto': auto, 'adaptive': adaptive,
                          # no AUTO cycle after the warm-up: no ratio (the thesis's heuristic failing)
                          'elec_ratio_adaptive_to_auto': (pd / pa) if auto['cycles'] and pa > 0 else None})
    doc = {'what': 'kite sim runs of the controller: ADAPTIVE vs AUTO, gear 2 (Table 6.4: bench_table64.py)',
           'duration_s': a.duration, 'machine': f'{platform.machine()} {os.cpu_count()} cpu',
           'load_average_before': load_before, 'load_average_after': os.getloadavg(),
           'wall_s': time.perf_counter() - t0,
           'adaptive_vs_auto': sweep,
           'adaptive_at_auto_relay': [dict(r, wind_mps=w) for w, r in zip(WINDS, same, strict=True)],
           'adaptive_without_spoiler': [dict(r, wind_mps=w) for w, r in zip(WINDS, bare, strict=True)],
           'rated_current': [dict(r, wind_mps=w, mode=m) for (w, m), r in
                             zip([(w, m) for w in RATED_WINDS for m in ('auto', 'adaptive')], rated_rows, strict=True)]}
    # the last latency figures are kept with their own load average (the comparison always: --compare writes it)
    old = json.load(open(a.out, encoding='utf-8')) if os.path.exists(a.out) else {}
    kept = ('latency_compare',) if not a.no_latency else ('latency', 'latency_load_average', 'latency_compare')
    doc.update({key: old[key] for key in kept if key in old})
    if not a.no_latency:
        doc['latency'] = [latency(r, composed=a.composed) for r in (50.0, 100.0)]
        doc['latency_load_average'] = os.getloadavg()
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=1, default=str)
    for s in sweep:
        print(f"{s['estimator']} {s['wind_mps']} m/s: AUTO {s['auto']['mean_elec_power_w']:.0f} W, ADAPTIVE "
              f"{s['adaptive']['mean_elec_power_w']:.0f} W, ratio {s['elec_ratio_adaptive_to_auto']}, "
              f"adaptive crash/stall/slack {s['adaptive']['crashed']}/{s['adaptive']['stalled']}/"
              f"{s['adaptive']['slack']}")
    for r in doc['adaptive_at_auto_relay']:
        print(f"ADAPTIVE at 80-160 m, {r['wind_mps']} m/s: {r['mean_elec_power_w']:.0f} W, stall {r['stalled']}, "
              f"slack {r['slack_time_s']:.1f} s")
    for r in doc['adaptive_without_spoiler']:
        print(f"ADAPTIVE without the spoiler, {r['wind_mps']} m/s: {r['mean_elec_power_w']:.0f} W, "
              f"stall {r['stalled']}, "
              f"slack {r['slack_time_s']:.1f} s, aero out of range {r['aero_out_of_range_s']:.1f} s")
    for r in doc['rated_current']:
        print(f"12.5 A rms limit, {r['mode']} {r['wind_mps']} m/s: {r['mean_elec_power_w']:.0f} W, "
              f"rms {r['main_current_rms_a']:.1f} A, cycles {r['cycles']}")
    print(f'wrote {a.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
