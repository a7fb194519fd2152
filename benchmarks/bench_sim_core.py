"""Benchmark of the kite_sim physics core: real-time factor on the baseline scenario at its default step.

Run from the repo root with env.sh sourced: python benchmarks/bench_sim_core.py
Writes docs/benchmarks/sim_core.json. Measures (a) the bare core: Plant.step over the scenario's whole
duration, (b) a batch loop as kite_control drives it: 50 Hz ticks of set_pulses + step(0.02) + truth()
+ analog() + encoder_events() with a relay deploy/retrieve controller (thesis 6.1), (c) the same at
other steps, and what one step costs. Wall-clock and CPU time are both reported (the machine is shared).
"""
from __future__ import annotations

import json
import math
import os
import platform
import time
from pathlib import Path

from kite_model.winch import THESIS_WINCH
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / 'docs' / 'benchmarks' / 'sim_core.json'
TICK_S = 0.02


def pulse_for(voltage_v: float, battery_v: float) -> float:
    return 1500.0 + 500.0 * max(-1.0, min(1.0, voltage_v / battery_v))


class Relay:
    """The thesis's Chapter 6 heuristic, crudely: launch, then deploy (Figure 10.8 law) to the maximum
    length, retrieve to the minimum, with the pitch set-point 20 deg / 1 deg."""

    def __init__(self, plant: Plant, lo_m=80.0, hi_m=160.0, deploy_a=20.0):
        self.p, self.lo, self.hi, self.deploy_a = plant, lo_m, hi_m, deploy_a
        self.mode = 'launch'
        self.cycles = 0

    def tick(self):
        p, tr = self.p, self.p.truth()
        m = THESIS_WINCH.main
        w = tr.motor_speed_radps
        if self.mode == 'launch':
            p.set_pitch_setpoint(math.radians(15))
            p.set_pulses(1000.0 if p.t < 4.0 else 1500.0, 1250.0)
            if tr.cable_length_m >= 0 and p.t > 4.0:
                self.mode = 'deploy'
        if self.mode == 'deploy':
            p.set_pitch_setpoint(math.radians(20))
            v = m.k_e_vs_per_rad * w - self.deploy_a * m.resistance_ohm if w > 0 else 0.0   # Figure 10.8
            p.set_pulses(pulse_for(v, tr.battery_voltage_v), 1560.0)
            if tr.cable_length_m > self.hi:
                self.mode = 'retrieve'
        elif self.mode == 'retrieve':
            p.set_pitch_setpoint(math.radians(1))
            p.set_pulses(1100.0, 1400.0)
            if tr.cable_length_m < self.lo:
                self.mode, self.cycles = 'deploy', self.cycles + 1
        return tr


def bare_core(name: str, overrides=(), duration_s=None, repeat=3):
    """Best of `repeat` runs (the machine is shared: the least-disturbed run is the core's own speed)."""
    wall = cpu = float('inf')
    for _ in range(repeat):
        sc = load_scenario(name, list(overrides))
        plant = Plant(sc)
        plant.set_pulses(1500.0, 1500.0)
        dur = duration_s or sc.duration_s
        w0, c0 = time.perf_counter(), time.process_time()
        plant.step(dur)
        wall, cpu = min(wall, time.perf_counter() - w0), min(cpu, time.process_time() - c0)
    steps = round(dur / plant.step_s)
    return {'scenario': name, 'step_s': plant.step_s, 'sim_s': dur, 'wall_s': wall, 'cpu_s': cpu,
            'rtf_wall': dur / wall, 'rtf_cpu': dur / cpu, 'us_per_step_cpu': cpu / steps * 1e6,
            'final_events': plant.events}


def batch_loop(name: str, duration_s=None):
    sc = load_scenario(name)
    plant = Plant(sc)
    relay = Relay(plant)
    dur = duration_s or sc.duration_s
    n_events = 0
    w0, c0 = time.perf_counter(), time.process_time()
    while plant.t < dur - 1e-9:
        relay.tick()
        plant.step(TICK_S)
        plant.analog()
        n_events += len(plant.encoder_events())
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    tr, e = plant.truth(), plant.energies()
    return {'scenario': name, 'step_s': plant.step_s, 'tick_s': TICK_S, 'sim_s': dur, 'wall_s': wall,
            'cpu_s': cpu, 'rtf_wall': dur / wall, 'rtf_cpu': dur / cpu, 'encoder_events': n_events,
            'cycles': relay.cycles, 'mean_mech_power_w': e['mech_in_j'] / dur,
            'mean_elec_power_generated_w': e['elec_generated_j'] / dur, 'events_history': len(plant.log.history),
            'final_cable_m': tr.cable_length_m}


def _cpu_per_call(fn, n):
    best = float('inf')
    for _ in range(3):
        c0 = time.process_time()
        for _ in range(n):
            fn()
        best = min(best, (time.process_time() - c0) / n)
    return best


def cost_breakdown():
    """CPU time of one derivative evaluation, one aero call and one RK4 step (4 derivatives + events,
    encoder sampling, bookkeeping), best of 3 (process time: robust to other load on the machine)."""
    sc = load_scenario('baseline', ['sim.start=airborne'])
    plant = Plant(sc)
    plant.set_pulses(1500.0, 1500.0)
    plant.step(1.0)
    inp = plant._inputs()
    x = list(plant.x)
    from kite_sim.aerodynamics import aero_body
    g = plant.glider
    deriv = _cpu_per_call(lambda: plant._deriv(plant.t, x, *inp), 20000)
    aero = _cpu_per_call(lambda: aero_body(g, -22.0, 0.1, 2.0, 0.01, 0.02, 0.01, -0.1, 0.01, 0.02, 0.0, 0.0), 20000)
    step = _cpu_per_call(lambda: plant._substep(plant.step_s), 5000)
    truth = _cpu_per_call(plant.truth, 5000)   # cached after the first call at a state
    plant.step(plant.step_s)
    truth_fresh = _cpu_per_call(lambda: (setattr(plant, '_aux', None), plant.truth()), 5000)
    return {'us_per_derivative': deriv * 1e6, 'us_per_aero_call': aero * 1e6, 'us_per_rk4_step': step * 1e6,
            'derivatives_per_step': 4, 'us_per_truth_fresh': truth_fresh * 1e6, 'us_per_truth_cached': truth * 1e6}


def main() -> int:
    load_before = os.getloadavg()
    results = {
        'what': 'kite_sim core real-time factor (simulated s per wall s), RK4, quasi-static motors',
        'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                    'loadavg_at_start': load_before},
        'target_rtf': 200.0,
        'baseline_bare_core': bare_core('baseline'),
        'baseline_batch_loop': batch_loop('baseline'),
        'step_sweep_airborne': [bare_core('baseline', ['sim.start=airborne', f'sim.step_s={h}'], 120.0, repeat=2)
                                for h in (0.04, 0.02, 0.01)],
        'gusty_bare_core': bare_core('gusty', repeat=2),
        'full_electrical_bare_core': bare_core('baseline', ['sim.start=airborne', 'sim.motor_model=full',
                                                            'sim.step_s=0.0002'], 2.0, repeat=1),
        'cost': cost_breakdown(),
    }
    results['machine']['loadavg_at_end'] = os.getloadavg()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(results, indent=2) + '\n')
    b, bl = results['baseline_bare_core'], results['baseline_batch_loop']
    print(f"baseline step {b['step_s']} s: core RTF {b['rtf_wall']:.0f}x wall / {b['rtf_cpu']:.0f}x cpu; "
          f"batch loop {bl['rtf_wall']:.0f}x wall / {bl['rtf_cpu']:.0f}x cpu; "
          f"{results['cost']['us_per_rk4_step']:.0f} us per RK4 step -> {OUT}")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
