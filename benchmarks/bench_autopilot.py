"""The emulated autopilot's pitch step response (kite_sim.pitch_step): how its gains were chosen.

A 5 -> 10 deg set-point step on a fixed tether at winds (airspeeds) of 15-40 m/s, for today's gains, for
the earlier hand-tuned set (Kp 3, Ki 2, Kd 0.45) under the same clamping anti-windup and for the other
candidates; and the 20 -> 18 -> 20 deg steps in each Table 6.4 row's steady reel-out. Writes
docs/benchmarks/autopilot.json; docs/sim.md ("Autopilot") has the table. Run from the repo root with env.sh
sourced: python benchmarks/bench_autopilot.py
"""
from __future__ import annotations

import json
import os
import platform
import time
from dataclasses import asdict

from kite_sim.autopilot import AutopilotGains
from kite_sim.pitch_step import pitch_step, reel_out_hold

WINDS = (15, 18, 22, 26, 30, 40)
EARLIER = {'pitch_kp': 3.0, 'pitch_ki': 2.0, 'pitch_kd': 0.45}
CANDIDATES = [{'pitch_kp': kp, 'pitch_ki': ki, 'pitch_kd': kd}
              for kp, ki, kd in ((4.0, 8.0, 0.5), (5.0, 10.0, 0.5), (6.0, 12.0, 0.6), (8.0, 12.0, 0.8))]
ROWS = ('thesis-6.2', 'thesis-6.4c', 'thesis-6.5b', 'thesis-6.5e')
CRITERIA = {'rise_time_s': 1.0, 'overshoot_pct': 15.0, 'abs_error_at_5s_deg': 0.5}


def meets(steps: list) -> bool:
    return all(s['rise_time_s'] < CRITERIA['rise_time_s'] and s['overshoot_pct'] < CRITERIA['overshoot_pct']
               and abs(s['error_at_5s_deg']) < CRITERIA['abs_error_at_5s_deg'] for s in steps)


def sweep(gains: dict) -> list:
    overrides = [f'glider.autopilot.{k}={v}' for k, v in gains.items()]
    return [asdict(pitch_step(w, 5.0, 10.0, overrides)) for w in WINDS]


def main() -> int:
    t0 = time.perf_counter()
    g = AutopilotGains()
    chosen = {'pitch_kp': g.pitch_kp, 'pitch_ki': g.pitch_ki, 'pitch_kd': g.pitch_kd}
    doc = {'what': 'pitch step 5 -> 10 deg on a fixed tether (kite_sim.pitch_step)',
           'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'load_average': os.getloadavg(),
           'chosen': {'gains': chosen, 'steps': sweep(chosen)},
           'earlier': {'gains': EARLIER, 'steps': sweep(EARLIER)}, 'criteria': CRITERIA,
           'candidates': [{'gains': c, 'steps': sweep(c)} for c in CANDIDATES],
           'table_6_4_reel_out_steps': [asdict(h) for sc in ROWS for h in reel_out_hold(sc, (18.0, 20.0))]}
    for entry in [doc['chosen'], doc['earlier'], *doc['candidates']]:
        entry['meets_criteria'] = meets(entry['steps'])
    doc['wall_s'] = time.perf_counter() - t0
    os.makedirs('docs/benchmarks', exist_ok=True)
    with open('docs/benchmarks/autopilot.json', 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=1)
    for c in doc['candidates']:
        worst = max(c['steps'], key=lambda s: s['overshoot_pct'])
        print(f"candidate {c['gains']}: meets {c['meets_criteria']}, largest overshoot {worst['overshoot_pct']:.1f} % "
              f"at {worst['wind_mps']} m/s")
    for h in doc['table_6_4_reel_out_steps']:
        print(f"{h['scenario']} reel-out, step to {h['to_deg']} deg: error {h['max_error_deg']:.2f} deg with "
              f"authority, {h['max_error_saturated_deg']:.2f} deg at the elevator limit "
              f"({h['saturated_fraction']:.0%} of the time), "
              f"{h['reel_out_speed_mps']:.2f} m/s")
    for name in ('chosen', 'earlier'):
        print(f"{name}: meets the criteria {doc[name]['meets_criteria']}")
        for s in doc[name]['steps']:
            print(f"{name} {doc[name]['gains']}: wind {s['wind_mps']} m/s (airspeed {s['airspeed_mps']:.1f}): rise "
                  f"{s['rise_time_s']:.2f} s, overshoot {s['overshoot_pct']:.1f} %, error at 5 s "
                  f"{s['error_at_5s_deg']:.2f} deg, largest elevator {s['max_elevator_rad']:.2f} rad")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
