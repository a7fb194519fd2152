"""The controller's current at the phase turns, in-process, with the graph's timing (issue 6 full graph, issue 10 soak).

`kite_tools.batch` gives the safety one reading per 20 ms control step; the graph's driver judges 125 Hz
readings, four of them past 29 A in a row trip it. This stand-in keeps that timing without DDS: the plant steps
8 ms, each step's 1122 reading goes to the driver's own `Safety` and to the controller's fast current guard
(`Limits.observe_raw`/`guard`, which may send a command between ticks), the estimator sees every encoder
event, the PhaseMachine runs at 50 Hz, and a command reaches the Sabertooth at the next 20 ms servo frame.
The airborne start is held until the first non-neutral pulse, as the sim node does.

Per configuration: the driver trip (time, or none), the largest true main current, the 8 ms samples above the
26 A set-point, cycles and mean electrical power. Writes docs/benchmarks/phase_turns.json.
    python benchmarks/bench_phase_turns.py [--duration S]
"""
from __future__ import annotations

import argparse
import json
import os
import time

from kite_control.control import phases as P
from kite_control.control.glider import GliderInfo
from kite_control.estimation.base import SensorSample
from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_model.rc_pulse import pulse_from_voltage, voltage_from_pulse
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_tools.batch import _estimator, controller_settings
from kite_winch_driver.safety import MAIN_OVERCURRENT, Safety

READING_S, CONTROL_S, FRAME_S, TELEMETRY_S = 0.008, 0.02, 0.02, 0.2
SET_POINT_A = 26.0
RELAY = ['controller.cycle.cable_min_m=95', 'controller.cycle.cable_max_m=115', 'controller.cycle.storage_current_a=0',
         'controller.cycle.deploy_current_a=20', 'controller.limits.main_current_cont_a=12.5', 'sim.start=airborne']
CONFIGS = {   # name: (scenario, overrides)
    'full-graph test (thesis defaults: retrieve 5 A at 1 deg), relay 95-115 m, airborne at 80 m': (
        'thesis-6.4c', RELAY + ['controller.cycle.retrieve_current_a=5', 'controller.cycle.pitch_retrieve_rad=0.01745',
                                'glider.airborne_length_m=80']),
    'the same, airborne at 100 m (the first reel-out from rest reaches the first turn at 4.2 m/s)': (
        'thesis-6.4c', RELAY + ['controller.cycle.retrieve_current_a=5',
                                'controller.cycle.pitch_retrieve_rad=0.01745']),
    'thesis-6.4c set-points (retrieve 3 A at -3 deg), relay 95-115 m': (
        'thesis-6.4c', RELAY + ['controller.cycle.retrieve_current_a=3',
                                'controller.cycle.pitch_retrieve_rad=-0.0524']),
    'soak (baseline, the node defaults: 15 A reel-out)': ('baseline', ['sim.start=airborne',
                                                                       'controller.limits.main_current_cont_a=12.5']),
}


def run(scenario: str, overrides, duration_s: float) -> dict:
    sc = load_scenario(scenario, list(overrides))
    settings = controller_settings(sc)
    _, est = _estimator(sc)
    plant, pm, safety = Plant(sc), P.PhaseMachine(settings), Safety()
    plant.lock_winch(True)
    held, requested = True, False
    t = next_control = next_frame = next_telemetry = 0.0
    glider = state = pending = None
    pulse_us = 1500.0
    last = None                      # (count, event time) repeated while the encoder is silent (driver keep-alive)
    max_i, over, trip, max_at = 0.0, 0, None, None
    while t < duration_s:
        if not held:
            plant.step(READING_S)
        t += READING_S
        truth, a = plant.truth(), plant.analog()
        i_main, v_bat = current_from_1122_ratio(a.main_current_ratio), voltage_from_1135(a.battery_sensor_v)
        v_applied = voltage_from_pulse(pulse_us, v_bat)
        safety.on_analog(t, a.main_current_ratio, a.storage_current_ratio, a.battery_sensor_v)
        if safety.faults & MAIN_OVERCURRENT:
            trip = round(t, 3)
            break
        if not held:
            if abs(truth.main_current_a) > max_i:
                max_i, max_at = abs(truth.main_current_a), (round(t, 2), P.MODE_NAMES[pm.mode], pm.phase)
            over += abs(truth.main_current_a) > SET_POINT_A
        events = [(e.position, e.event_time_s) for e in plant.encoder_events()]
        if not events:
            events = [last] if last else [(int(plant.encoder.reported), t)]   # the 1047's position on attach
        for count, event_t in events:
            state = est.update(SensorSample(t_s=t, encoder_count=count, encoder_event_time_s=event_t,
                                            main_current_a=i_main,
                                            storage_current_a=current_from_1122_ratio(a.storage_current_ratio),
                                            battery_voltage_v=v_bat, main_applied_voltage_v=v_applied,
                                            storage_applied_voltage_v=0.0))
            last = (count, event_t)
        v = pm.on_raw_reading(t, i_main, v_applied)        # the fast current guard, as the node calls it
        if v is not None and requested:
            pending = v
        if t >= next_telemetry - 1e-9:
            glider = GliderInfo(t_s=t, link_ok=True, relative_altitude_m=truth.height_m,
                                airspeed_mps=truth.airspeed_mps, pitch_rad=truth.pitch_rad)
            next_telemetry += TELEMETRY_S
        if t >= next_control - 1e-9:
            next_control += CONTROL_S
            if not requested and state is not None and state.valid:
                requested = pm.request_mode(P.MODE_AUTO, P.Context(t, state, glider, 0))[0]
            pending = pm.update(t, state, glider, 0).main_voltage_v
            if requested:
                plant.set_pitch_setpoint(pm.demand.pitch_setpoint_rad)
        if t >= next_frame - 1e-9:
            next_frame += FRAME_S
            if pending is not None:
                pulse_us, _ = pulse_from_voltage(pending, v_bat if v_bat > 1.0 else 24.0)
                plant.set_pulses(pulse_us, 1500.0)
                pending = None
                if held and abs(pulse_us - 1500.0) > 0.5:
                    held = False
                    plant.lock_winch(False)
    cycles = pm.accounting.as_list()[1:]            # the first starts off the relay
    duration = sum(c['duration_s'] for c in cycles)
    return {'scenario': scenario, 'overrides': list(overrides), 'sim_s': round(t, 2), 'driver_trip_s': trip,
            'max_true_main_current_a': round(max_i, 1), 'max_current_at': max_at, 'samples_over_26_a': over,
            'cycles': len(cycles), 'final_mode': P.MODE_NAMES[pm.mode],
            'mean_elec_power_w': round(sum(c['elec_energy_generated_j'] for c in cycles) / duration, 1)
            if duration > 0 else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=600.0)
    ap.add_argument('--out', default='docs/benchmarks/phase_turns.json')
    ap.add_argument('--only', default='', help='run only the configurations whose name contains this')
    a = ap.parse_args()
    out = {'duration_s': a.duration, 'load_average_before': os.getloadavg()[0], 'runs': {}}
    for name, (scenario, overrides) in CONFIGS.items():
        if a.only not in name:
            continue
        t0 = time.perf_counter()
        r = run(scenario, overrides, a.duration)
        r['wall_s'] = round(time.perf_counter() - t0, 1)
        out['runs'][name] = r
        print(name, json.dumps(r))
    with open(a.out, 'w') as f:
        json.dump(out, f, indent=1)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
