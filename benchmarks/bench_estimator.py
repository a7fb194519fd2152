"""Benchmark of the two estimators on the simulator with its sensor noise: speed and tension RMS errors and
the speed delay against the sim's truth (docs/perf/estimator.md; figures to docs/benchmarks/estimator.json).

Each scenario (baseline: steady 22 m/s; gusty: thesis 6.9 wind noise and two gusts) is flown through
pumping cycles with the glider started airborne. A scripted winch driver, independent of both estimators,
uses the truth: deploy by the Figure 10.8 law at 15 A (tension near the target's 150 N), retrieve at
-18 V, storage drum held at 4 A, relay at 80 / 160 m of cable, pitch 20 / 1 deg.
The sensors are the sim's Phidget models: encoder events on the 8 ms grid, 1122 / 1135 readings every
8 ms with noise and quantisation, converted as the driver does; one sample per encoder event (a repeat
of the last count when the encoder is silent for 0.1 s), the applied voltage from the pulse and the
measured battery voltage (Figure 10.17). The same sample stream feeds both estimators, so they are
compared on identical data.

    python benchmarks/bench_estimator.py [--duration 300] [--out docs/benchmarks/estimator.json]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

import numpy as np

from kite_control.estimation import make_estimator
from kite_control.estimation.base import SensorSample
from kite_control.estimation.metrics import estimation_errors, rms
from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_model.rc_pulse import pulse_from_voltage, voltage_from_pulse
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario

STEP_S = 0.004            # plant step: half the encoder's 8 ms event grid
ANALOG_EVERY = 2          # 1122 / 1135 read every 8 ms (125 Hz)
CONTROL_EVERY = 5         # the scripted winch driver at 50 Hz
KEEPALIVE_S = 0.1         # a silent encoder: repeat the last count at 10 Hz
DEPLOY_A, STORAGE_A, RETRIEVE_V = 15.0, 4.0, -18.0
CABLE_MIN_M, CABLE_MAX_M = 80.0, 160.0
PITCH_DEPLOY, PITCH_RETRIEVE = math.radians(20.0), math.radians(1.0)
TARGET_LOAD_N = 150.0
# the estimators compared: the thesis's lag filters with their defaults (smoothing for noisy data), the same
# retuned as fast as this sim's noiseless encoder allows (a fairer baseline), and the Kalman filter
FAST_LAG = {'position_tau_s': 0.002, 'derivative_tau_s': 0.01, 'speed_tau_s': 0.01, 'accel_tau_s': 0.03}
VARIANTS = {'lag': ('lag', {}), 'lag_fast': ('lag', FAST_LAG), 'kalman': ('kalman', {})}
KINDS = tuple(VARIANTS)


def fly(scenario_name: str, duration_s: float, keep_samples: bool = False):
    sc = load_scenario(scenario_name)
    plant = Plant(sc)
    if sc.raw['sim']['start'] != 'airborne':
        plant.launch_airborne()
    wp = sc.winch_params()
    m, st = wp.main, wp.storage
    ks = wp.storage_pulley_ratio / wp.drum_radius_empty_m
    ests = {name: make_estimator(kind, wp, **settings) for name, (kind, settings) in VARIANTS.items()}
    cpu = {k: 0.0 for k in KINDS}
    rec = {'t': [], 'speed': [], 'tension': []}
    rec.update({f'{k}_{f}': [] for k in KINDS for f in ('speed', 'tension', 'valid')})
    deploying = True
    main_pulse = storage_pulse = 1500.0
    reading = None
    last_count, last_event_t, last_sample_t = None, None, -1.0
    n_steps = int(round(duration_s / STEP_S))
    cycles = 0
    kept = []
    for j in range(1, n_steps + 1):
        plant.step(STEP_S)
        t = plant.t
        if j % ANALOG_EVERY == 0 or reading is None:
            a = plant.analog()
            vb = voltage_from_1135(a.battery_sensor_v)
            reading = (current_from_1122_ratio(a.main_current_ratio), current_from_1122_ratio(a.storage_current_ratio),
                       vb, voltage_from_pulse(main_pulse, vb), voltage_from_pulse(storage_pulse, vb))
        events = [(e.position, e.event_time_s) for e in plant.encoder_events()]
        if not events and last_count is not None and t - last_sample_t >= KEEPALIVE_S - 1e-9:
            events = [(last_count, last_event_t)]
        truth = plant.truth()
        for count, ev_t in events:
            s = SensorSample(t, count, ev_t, reading[0], reading[1], reading[2], reading[3], reading[4])
            last_count, last_event_t, last_sample_t = count, ev_t, t
            if keep_samples:
                kept.append(s)
            rec['t'].append(t)
            rec['speed'].append(truth.cable_speed_mps)
            rec['tension'].append(truth.tension_n)
            for k, est in ests.items():
                c0 = time.process_time()
                out = est.update(s)
                cpu[k] += time.process_time() - c0
                rec[f'{k}_speed'].append(out.cable_speed_mps)
                rec[f'{k}_tension'].append(out.tension_n)
                rec[f'{k}_valid'].append(out.valid)
        if j % CONTROL_EVERY == 0:
            # the scripted driver: relay on the true cable length, laws on the true speed
            if deploying and truth.cable_length_m >= CABLE_MAX_M:
                deploying = False
            elif not deploying and truth.cable_length_m <= CABLE_MIN_M:
                deploying, cycles = True, cycles + 1
            w = truth.motor_speed_radps
            v_main = m.k_e_vs_per_rad * w - m.resistance_ohm * DEPLOY_A if deploying else RETRIEVE_V  # Fig 10.8
            v_storage = st.k_e_vs_per_rad * ks * truth.cable_speed_mps - st.resistance_ohm * STORAGE_A
            v_main = max(0.0, min(24.0, v_main)) if deploying else v_main
            v_storage = max(-12.0, min(12.0, v_storage))
            vb = reading[2] if reading[2] > 1.0 else 24.0
            main_pulse, _ = pulse_from_voltage(v_main, vb)
            storage_pulse, _ = pulse_from_voltage(v_storage, vb, 1250.0, 1750.0)
            plant.set_pulses(main_pulse, storage_pulse)
            plant.set_pitch_setpoint(PITCH_DEPLOY if deploying else PITCH_RETRIEVE)
    if keep_samples:
        rec['samples'] = kept
    return sc, rec, cpu, cycles, plant


def transient_mask(t, v, accel_mps2=5.0, half_window_s=0.3):
    """Samples within 0.3 s of a true cable acceleration above 5 m/s^2: the relay's switches, where the
    tether goes slack and snaps taut again (the sim's inelastic jerk steps the speed)."""
    acc = np.gradient(v, t)
    mask = np.zeros(t.size, dtype=bool)
    for i in np.where(np.abs(acc) > accel_mps2)[0]:
        lo, hi = np.searchsorted(t, [t[i] - half_window_s, t[i] + half_window_s])
        mask[lo:hi] = True
    return mask


def evaluate(rec, cpu, kind):
    t = np.array(rec['t'])
    v, tn = np.array(rec['speed']), np.array(rec['tension'])
    ev, et = np.array(rec[f'{kind}_speed']), np.array(rec[f'{kind}_tension'])
    # every sample after the first 2 s (the start transient), valid or not: a filter that flags itself
    # invalid through a transient does not get to leave the transient out
    ok = t > t[0] + 2.0
    out = estimation_errors(t[ok], v[ok], ev[ok], tn[ok], et[ok])
    out['valid_fraction'] = float(np.mean(np.array(rec[f'{kind}_valid'])[ok]))
    quiet = ok & ~transient_mask(t, v)
    out['speed_rms_error_mps_quiet'] = rms(ev[quiet] - v[quiet])
    out['tension_rms_error_n_quiet'] = rms(et[quiet] - tn[quiet])
    out['speed_rms_error_mps_transients'] = rms(ev[ok & ~quiet] - v[ok & ~quiet])
    load = ok & (tn <= TARGET_LOAD_N) & (tn > 0.0)
    out['tension_rms_error_n_loads_to_150n'] = rms(et[load] - tn[load])
    out['tension_max_abs_error_n_loads_to_150n'] = float(np.max(np.abs(et[load] - tn[load])))
    out['speed_max_abs_error_mps'] = float(np.max(np.abs(ev[ok] - v[ok])))
    out['samples'] = int(ok.sum())
    out['cpu_us_per_sample'] = 1e6 * cpu[kind] / len(t)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=300.0, help='simulated seconds per scenario')
    ap.add_argument('--scenarios', nargs='+', default=['baseline', 'gusty'])
    ap.add_argument('--out', default=os.path.join('docs', 'benchmarks', 'estimator.json'))
    args = ap.parse_args()
    results = {'what': 'estimator errors against the sim truth, one sample stream for all estimators',
               'variants': {name: {'kind': kind, 'settings': st} for name, (kind, st) in VARIANTS.items()},
               'python': platform.python_version(), 'duration_s': args.duration, 'scenarios': {}}
    for name in args.scenarios:
        wall0 = time.perf_counter()
        sc, rec, cpu, cycles, plant = fly(name, args.duration)
        t = np.array(rec['t'])
        tn = np.array(rec['tension'])
        scen = {'description': sc.raw.get('description', ''), 'relay_cycles': cycles,
                'transient_fraction': float(np.mean(transient_mask(t, np.array(rec['speed'])))),
                'samples_per_s': len(t) / args.duration, 'true_tension_max_n': float(tn.max()),
                'true_tension_mean_n': float(tn.mean()),
                'true_speed_range_mps': [float(np.min(rec['speed'])), float(np.max(rec['speed']))],
                'sim_events_bits': plant.events, 'wall_s': None}
        for kind in KINDS:
            scen[kind] = evaluate(rec, cpu, kind)
        lag, kal = scen['lag'], scen['kalman']
        scen['kalman_speed_rms_over_lag'] = kal['speed_rms_error_mps'] / lag['speed_rms_error_mps']
        scen['kalman_speed_rms_over_lag_fast'] = kal['speed_rms_error_mps'] / scen['lag_fast']['speed_rms_error_mps']
        scen['targets'] = {
            'kalman_speed_rms_le_third_of_lag': scen['kalman_speed_rms_over_lag'] <= 1.0 / 3.0,
            'kalman_delay_le_10ms': abs(kal['speed_delay_s']) <= 0.010,
            'kalman_tension_rms_le_10n_loads_to_150n': kal['tension_rms_error_n_loads_to_150n'] <= 10.0,
        }
        scen['wall_s'] = time.perf_counter() - wall0
        results['scenarios'][name] = scen
        print(f"{name}: {cycles} cycles, T max {scen['true_tension_max_n']:.0f} N, {len(t)} samples, "
              f"{scen['wall_s']:.0f} s wall")
        for kind in KINDS:
            r = scen[kind]
            print(f"  {kind:8s} speed rms {r['speed_rms_error_mps']:.4f} m/s  "
                  f"delay {1000 * r['speed_delay_s']:.1f} ms  tension rms {r['tension_rms_error_n']:.1f} N "
                  f"(loads <= 150 N: {r['tension_rms_error_n_loads_to_150n']:.1f} N)  "
                  f"{r['cpu_us_per_sample']:.0f} us/sample")
        print(f"  targets: {scen['targets']}")
    os.makedirs(os.path.dirname(args.out) or '.', exist_ok=True)
    with open(args.out, 'w', encoding='utf-8') as f:
        json.dump(results, f, indent=2)
        f.write('\n')
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
