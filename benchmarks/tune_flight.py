"""A tuned gain schedule flown on the full graph: sim (thesis-6.4c, airborne start, gusts), winch_driver (sim
backend), estimator, mavlink_bridge and the controller in ADAPTIVE with `gain_schedule_file` set, as separate
processes over DDS and MAVLink/UDP, until the controller has counted 6 cycles (5 whole ones after the first,
which starts off the relay) or faults. Used by bench_tune.py; also on its own:
    python benchmarks/tune_flight.py SCHEDULE.yaml [--wind 22] [--json OUT.json]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CYCLES_WANTED = 6
GEAR = '2.0'


def _graph(schedule: str, wind: float, port: int):
    from helpers.procs import start_node
    sim_set = [f'wind.speed_mps={wind:g}', 'wind.noise_psd=[0.05,0.05,0.005]', 'glider.airborne_length_m=80']
    return [start_node('kite_sim', 'sim', '-p', 'scenario:=thesis-6.4c', '-p', 'start_airborne:=true',
                       '-p', f'set:={json.dumps(sim_set)}', '-p', f'mavlink_url:=udpout:127.0.0.1:{port}'),
            start_node('kite_winch_driver', 'winch_driver', '-p', 'backend:=sim'),
            start_node('kite_control', 'estimator', '-p', 'estimator:=lag', '-p', f'winch.gear_ratio:={GEAR}'),
            start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}'),
            start_node('kite_control', 'controller', '-p', 'start_mode:=adaptive', '-p', f'winch.gear_ratio:={GEAR}',
                       '-p', f'gain_schedule_file:={os.path.abspath(schedule)}',
                       # no drum, as test_full_graph.py: with it the storage motor tripped over-speed (0x8) 6 s in
                       '-p', 'cycle.storage_current_a:=0.0',
                       '-p', 'reactions.estimate_timeout_s:=1.5')]   # a loaded machine


def _figures(st, procs, t0: float) -> dict:
    cycles = [c for c in st.cycles if c.index >= 2] if st else []   # the first starts off the relay
    energy = sum(c.elec_energy_generated_j for c in cycles)
    log = procs[-1].output()
    return {'wall_s': round(time.monotonic() - t0, 1), 'cycles_counted': st.cycle_count if st else 0,
            'whole_cycles': len(cycles), 'final_mode': st.mode_name if st else None,
            'last_reason': st.last_transition_reason if st else None,
            'cycles': [{'index': c.index, 'duration_s': round(c.duration_s, 2),
                        'mean_elec_power_w': round(c.mean_elec_power_w, 2),
                        'mean_mech_power_w': round(c.mean_mech_power_w, 2)} for c in cycles],
            'net_elec_energy_j': round(energy, 1),
            'mean_elec_power_w': round(energy / sum(c.duration_s for c in cycles), 2) if cycles else None,
            'schedule_loaded': 'gain schedule ' in log,
            'schedule_applications': log.count('gain schedule at '),
            'schedule_log': [ln for ln in log.splitlines() if 'gain schedule' in ln][:4],
            'load_average_end': os.getloadavg()}


def fly(schedule: str, wind: float = 22.0, timeout_s: float = 1200.0) -> dict:
    """The figures of the flight (cycles, powers, whether the controller loaded and applied the schedule)."""
    sys.path.insert(0, os.path.join(HERE, '..', 'tests'))
    from kite_interfaces.msg import ControllerStatus

    from helpers.procs import free_udp_port
    from helpers.ros import Watcher
    load0, t0 = os.getloadavg(), time.monotonic()
    procs = _graph(schedule, wind, free_udp_port())
    w = Watcher('tune_flight')
    try:
        w.subscribe(ControllerStatus, '/controller/status', keep=50)

        def over() -> bool:
            st = w.last('/controller/status')
            return st is not None and (st.cycle_count >= CYCLES_WANTED or st.mode == ControllerStatus.MODE_FAULT
                                       or not procs[-1].alive())
        done = w.wait_for(over, timeout_s)
        out = _figures(w.last('/controller/status'), procs, t0)
        out.update(wind_mps=wind, schedule=schedule, finished=done, load_average_start=load0)
        return out
    finally:
        w.close()
        _ = [p.stop() for p in procs[::-1]]     # the controller first: it stops driving before the plant goes


def main() -> int:
    ap = argparse.ArgumentParser(description='A gain schedule flown on the full graph until 5 whole cycles.')
    ap.add_argument('schedule')
    ap.add_argument('--wind', type=float, default=22.0)
    ap.add_argument('--json', default=None)
    a = ap.parse_args()
    res = fly(a.schedule, a.wind)
    print(json.dumps({k: v for k, v in res.items() if k != 'cycles'}, indent=1))
    if a.json:
        with open(a.json, 'w', encoding='utf-8') as f:
            json.dump(res, f, indent=1)
    return 0 if res['whole_cycles'] >= 5 and res['final_mode'] == 'ADAPTIVE' else 1


if __name__ == '__main__':
    raise SystemExit(main())
