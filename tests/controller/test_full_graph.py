"""The full graph as separate processes (sim, winch_driver with the sim backend, estimator, controller,
mavlink_bridge) over DDS and MAVLink/UDP: AUTO at 22 m/s generates net positive electrical energy over
at least 5 cycles. About 3 minutes of real time (six ~29 s cycles and the start), in `make test`; the same
for ADAPTIVE with the Kalman estimator (six ~24 s cycles) in `make soak`.

Figures (cycles, energy per cycle, mean electrical power, faults, peak true current, the moment the
sim unlocked the winch) are printed and, when $KITE_FULL_GRAPH_JSON names a file, written there as JSON
(docs/perf/controller_graph.md was written from it)."""
import json
import os
import threading
import time
from collections import deque

import pytest

from helpers.procs import free_udp_port, start_node
from helpers.ros import Watcher

pytestmark = [pytest.mark.integration, pytest.mark.timeout(900)]
GEAR = '2.0'   # the thesis glider and winch at gear 2 (thesis-6.4c's sim scenario, 22 m/s); set-points below
CYCLES_WANTED = 6  # the first cycle starts off the relay (the airborne start at 100 m): 5 whole ones after it
DRIVER_SELF_CLEARING = 1 | 256   # COMMAND_STALE, NOT_ARMED: the controller re-arms those itself


# a short relay (95..115 m) so six cycles fit in a few minutes
RELAY = ('-p', 'cycle.cable_min_m:=95.0', '-p', 'cycle.cable_max_m:=115.0')


def test_auto_generates_over_five_cycles_at_22_mps():
    # the thesis's default set-points (deploy 20 A at 20 deg, retrieve 5 A at 1 deg; DESIGN.md 6), not
    # thesis-6.4c's 3 A at -3 deg: there the glider dives in faster than the drum reels in, and the slack,
    # taken up, snaps the current past the driver's 29 A (measured, docs/perf/controller_graph.md section 7)
    _five_cycles('auto', 'lag', ('-p', 'cycle.deploy_current_a:=20.0', '-p', 'cycle.retrieve_current_a:=5.0',
                                 '-p', 'cycle.pitch_deploy_rad:=0.349', '-p', 'cycle.pitch_retrieve_rad:=0.01745'))


@pytest.mark.soak
def test_adaptive_with_the_kalman_estimator_generates_over_five_cycles_at_22_mps():
    # issue 18: ADAPTIVE on the nodes' default estimator, its own set-points, the same short relay
    _five_cycles('adaptive', 'kalman', ('-p', 'adaptive.cable_max_m:=115.0'))


def _five_cycles(mode: str, estimator: str, set_points: tuple) -> None:
    from kite_interfaces.msg import ControllerStatus, SimTruth, WinchSensors
    port = free_udp_port()
    procs = [
        # the held airborne start is at rest in the ground frame: started at 100 m the glider reached the first
        # turn (115 m) at 4.2 m/s, faster than any later reel-out, and the slack taken up after that turn snapped
        # 36-50 A (measured: benchmarks/bench_phase_turns.py, docs/perf/controller.md); from 80 m the flight has
        # settled by then, and every later turn stays under 26 A over 600 s
        start_node('kite_sim', 'sim', '-p', 'scenario:=thesis-6.4c', '-p', 'start_airborne:=true',
                   '-p', "set:=['glider.airborne_length_m=80']", '-p', f'mavlink_url:=udpout:127.0.0.1:{port}'),
        start_node('kite_winch_driver', 'winch_driver', '-p', 'backend:=sim'),
        start_node('kite_control', 'estimator', '-p', f'estimator:={estimator}', '-p', f'winch.gear_ratio:={GEAR}'),
        start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}'),
        start_node('kite_control', 'controller', '-p', f'start_mode:={mode}', '-p', f'winch.gear_ratio:={GEAR}',
                   *RELAY, *set_points, '-p', 'cycle.storage_current_a:=0.0',   # no drum
                   '-p', 'reactions.estimate_timeout_s:=1.5'),   # a loaded test machine
    ]
    expected_mode = ControllerStatus.MODE_AUTO if mode == 'auto' else ControllerStatus.MODE_ADAPTIVE
    seen = {'faults': 0, 'fault_times': [], 'attached': False, 'startup_flags': 0, 'max_true_current_a': 0.0,
            'first_drive_t': None, 'fault_modes': [], 'trip_trace': None, 'phase': 0, 'reason': None,
            'transitions': []}
    # the last 2 s of truth and raw readings, frozen at the first driver fault: what led to the trip
    truth_ring, raw_ring = deque(maxlen=200), deque(maxlen=250)
    lock = threading.Lock()
    w = Watcher('full_graph_test')
    t0 = time.monotonic()

    def on_sensors(msg):
        with lock:
            raw_ring.append((round(time.monotonic() - t0, 3), round(msg.main_current_a, 2),
                             round(msg.main_applied_voltage_v, 2)))
            if not seen['attached']:
                # before the sim's first analog the driver rightly reports DEVICE_DETACHED (the sim process starts
                # beside it); the run's faults count from the first reading with the device there
                if msg.fault_flags & WinchSensors.FAULT_DEVICE_DETACHED:
                    seen['startup_flags'] |= msg.fault_flags
                    return
                seen['attached'] = True
            new = msg.fault_flags & ~seen['faults']
            if new:
                seen['fault_times'].append((round(time.monotonic() - t0, 2), int(msg.fault_flags)))
            if new & 4 and seen['trip_trace'] is None:   # FAULT_MAIN_OVERCURRENT
                seen['trip_trace'] = {'truth (sim_t, i_A, v_mps, T_N, V_V, l_m, phase)': list(truth_ring),
                                      'raw (wall_t, i_A, V_applied)': list(raw_ring)}
            seen['faults'] |= msg.fault_flags

    def on_truth(msg):
        with lock:
            seen['max_true_current_a'] = max(seen['max_true_current_a'], abs(msg.main_current_a))
            truth_ring.append((round(msg.sim_time_s, 3), round(msg.main_current_a, 2), round(msg.cable_speed_mps, 2),
                               round(msg.tension_n, 1), round(msg.main_voltage_v, 2), round(msg.cable_length_m, 2),
                               seen['phase']))
            if seen['first_drive_t'] is None and msg.pulses_engaged and abs(msg.main_pulse_us - 1500.0) > 0.5:
                seen['first_drive_t'] = msg.sim_time_s

    def on_status(msg):
        seen['phase'] = msg.phase
        if msg.last_transition_reason != seen['reason']:      # the controller's story, for a failure's reader
            seen['reason'] = msg.last_transition_reason
            seen['transitions'].append((round(time.monotonic() - t0, 2), msg.mode_name, msg.last_transition_reason))
        if msg.mode == ControllerStatus.MODE_FAULT and not seen['fault_modes']:
            seen['fault_modes'].append(msg.last_transition_reason)

    try:
        w.subscribe(ControllerStatus, '/controller/status', keep=50)
        w.node.create_subscription(WinchSensors, '/winch/sensors', on_sensors, 50)
        w.node.create_subscription(SimTruth, '/sim/truth', on_truth, 50)
        w.node.create_subscription(ControllerStatus, '/controller/status', on_status, 10)
        done = w.wait_for(lambda: (w.last('/controller/status') is not None
                                   and (w.last('/controller/status').cycle_count >= CYCLES_WANTED
                                        or w.last('/controller/status').mode == ControllerStatus.MODE_FAULT)),
                          600.0)
        st = w.last('/controller/status')
        logs = '\n'.join(p.name + ':\n' + p.output()[-3000:] for p in procs)
        cycles = [c for c in st.cycles if c.index >= 2] if st else []   # the first starts off the relay
        energy = sum(c.elec_energy_generated_j for c in cycles)
        figures = {
            'wall_s': round(time.monotonic() - t0, 1), 'cycles_counted': st.cycle_count if st else 0,
            'cycles': [{'index': c.index, 'duration_s': round(c.duration_s, 2),
                        'elec_energy_j': round(c.elec_energy_generated_j, 1),
                        'mech_energy_j': round(c.mech_energy_j, 1),
                        'mean_elec_power_w': round(c.mean_elec_power_w, 2),
                        'mean_mech_power_w': round(c.mean_mech_power_w, 2)} for c in cycles],
            'net_elec_energy_j': round(energy, 1),
            'mean_elec_power_w': round(energy / sum(c.duration_s for c in cycles), 2) if cycles else None,
            'final_mode': st.mode_name if st else None,
            'last_reason': st.last_transition_reason if st else None,
            'driver_fault_flags_seen': seen['faults'], 'driver_fault_onsets': seen['fault_times'],
            'driver_startup_flags': seen['startup_flags'],
            'controller_fault': seen['fault_modes'], 'max_true_main_current_a': round(seen['max_true_current_a'], 1),
            'first_drive_pulse_sim_t_s': seen['first_drive_t'], 'load_average_end': os.getloadavg()[0],
            'trip_trace': seen['trip_trace'], 'transitions': seen['transitions'][-40:],
        }
        figures.update(mode=mode, estimator=estimator)
        print('full graph figures:', json.dumps(figures))
        if os.environ.get('KITE_FULL_GRAPH_JSON'):
            with open(os.environ['KITE_FULL_GRAPH_JSON'], 'w') as f:
                json.dump(figures, f, indent=1)
        if not (done and st is not None and st.mode == expected_mode):
            print(logs)    # pytest cuts an assertion's message short: the nodes' logs whole
        assert done and st is not None, (st, logs)
        assert st.mode == expected_mode, (st.last_transition_reason, figures, logs)
        assert len(cycles) >= 5, figures
        assert energy > 0.0, figures
        # the driver never tripped on anything but its self-clearing watchdog latch / not-armed hold
        assert seen['attached'], figures
        assert seen['faults'] & ~DRIVER_SELF_CLEARING == 0, figures
    finally:
        w.close()
        for p in reversed(procs):
            p.stop()
