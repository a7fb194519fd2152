"""The controller's current at the phase turns, in-process, with the graph's timing (issue 6 full graph, issue 10 soak).

`kite_tools.batch` gives the safety one reading per 20 ms control step; the graph's driver judges 125 Hz
readings, four of them past 29 A in a row trip it. This stand-in keeps that timing without DDS: the plant steps
8 ms, each step's 1122 reading goes to the driver's own `Safety` and to the controller's fast current guard
(`Limits.observe_raw`/`guard`, which may send a command between ticks), the estimator sees every encoder
event, the PhaseMachine runs at 50 Hz, and a command reaches the Sabertooth at the next 20 ms servo frame.
The airborne start is held until the first non-neutral pulse, as the sim node does.

--latency-ms delays every command by that much before the driver has it (the DDS hops on a loaded machine:
the full-graph test's trip under `make test` load). Per configuration: the driver trip (time, or none), the
largest true main current, the 8 ms samples above the 26 A set-point, cycles and mean electrical power.
Writes docs/benchmarks/phase_turns.json.
    python benchmarks/bench_phase_turns.py [--duration S] [--latency-ms 0,20,40,60] [--only TEXT] [--out FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import time
from collections import deque

from kite_control.control import phases as P
from kite_control.control.glider import GliderInfo
from kite_control.estimation.base import SensorSample
from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_model.rc_pulse import pulse_from_voltage, voltage_from_pulse
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_tools.batch import _estimator, controller_settings
from kite_winch_driver.current_clamp import CurrentClamp
from kite_winch_driver.safety import MAIN_OVERCURRENT, Safety, SafetySettings

READING_S, CONTROL_S, FRAME_S, TELEMETRY_S = 0.008, 0.02, 0.02, 0.2
SET_POINT_A = 26.0
CLAMP_A = SafetySettings().main_clamp_current_a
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


def run(scenario: str, overrides, duration_s: float, latency_s: float = 0.0, clamp_a: float = CLAMP_A) -> dict:
    """latency_s: each command reaches the driver this long after it was computed (DDS hops on a loaded machine);
    clamp_a: the driver's current clamp (its PulseFrame's, on the newest reading each frame; 0: none)."""
    sc = load_scenario(scenario, list(overrides))
    settings = controller_settings(sc)
    _, est = _estimator(sc)
    plant, pm, safety = Plant(sc), P.PhaseMachine(settings), Safety()
    plant.lock_winch(True)
    held, requested = True, False
    t = next_control = next_frame = next_telemetry = 0.0
    glider = state = None
    pending = deque()                # (time the driver has it, voltage)
    command_v, clamp, r_ohm = None, CurrentClamp(), settings.winch.resistance_ohm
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
        clamp.observe(t, i_main, v_applied, r_ohm, FRAME_S)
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
            pending.append((t + latency_s, v))
        if t >= next_telemetry - 1e-9:
            glider = GliderInfo(t_s=t, link_ok=True, relative_altitude_m=truth.height_m,
                                airspeed_mps=truth.airspeed_mps, pitch_rad=truth.pitch_rad)
            next_telemetry += TELEMETRY_S
        if t >= next_control - 1e-9:
            next_control += CONTROL_S
            if not requested and state is not None and state.valid:
                requested = pm.request_mode(P.MODE_AUTO, P.Context(t, state, glider, 0))[0]
            pending.append((t + latency_s, pm.update(t, state, glider, 0).main_voltage_v))
            if requested:
                plant.set_pitch_setpoint(pm.demand.pitch_setpoint_rad)
        if t >= next_frame - 1e-9:
            next_frame += FRAME_S
            while pending and pending[0][0] <= t + 1e-9:
                command_v = pending.popleft()[1]
            if command_v is not None:      # the driver's frame: the newest command, within its current clamp
                v_out = clamp.clamp(command_v, clamp_a, r_ohm)[0] if clamp_a > 0.0 else command_v
                pulse_us, _ = pulse_from_voltage(v_out, v_bat if v_bat > 1.0 else 24.0)
                plant.set_pulses(pulse_us, 1500.0)
                if held and abs(pulse_us - 1500.0) > 0.5:
                    held = False
                    plant.lock_winch(False)
    cycles = pm.accounting.as_list()[1:]            # the first starts off the relay
    duration = sum(c['duration_s'] for c in cycles)
    return {'scenario': scenario, 'overrides': list(overrides), 'latency_s': latency_s, 'driver_clamp_a': clamp_a,
            'clamped_frames': clamp.frames, 'sim_s': round(t, 2),
            'driver_trip_s': trip,
            'max_true_main_current_a': round(max_i, 1), 'max_current_at': max_at, 'samples_over_26_a': over,
            'cycles': len(cycles), 'final_mode': P.MODE_NAMES[pm.mode],
            'mean_elec_power_w': round(sum(c['elec_energy_generated_j'] for c in cycles) / duration, 1)
            if duration > 0 else None}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=600.0)
    ap.add_argument('--out', default='docs/benchmarks/phase_turns.json')
    ap.add_argument('--latency-ms', default='0', help='command latency, controller to driver, ms (a comma list: '
                    'one run per value)')
    ap.add_argument('--no-clamp', action='store_true', help="without the driver's current clamp")
    ap.add_argument('--only', default='', help='run only the configurations whose name contains this '
                    '(a comma list: any of them)')
    a = ap.parse_args()
    out = {'duration_s': a.duration, 'load_average_before': os.getloadavg()[0], 'runs': {}}
    for name, (scenario, overrides) in CONFIGS.items():
        if not any(part in name for part in a.only.split(',')):
            continue
        for latency_ms in (float(v) for v in a.latency_ms.split(',')):
            t0 = time.perf_counter()
            r = run(scenario, overrides, a.duration, latency_ms / 1e3, 0.0 if a.no_clamp else CLAMP_A)
            r['wall_s'] = round(time.perf_counter() - t0, 1)
            key = name if latency_ms == 0.0 else f'{name}, commands {latency_ms:g} ms late'
            key += ', no driver clamp' if a.no_clamp else ''
            out['runs'][key] = r
            print(key, json.dumps(r), flush=True)
    with open(a.out, 'w') as f:
        json.dump(out, f, indent=1)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
