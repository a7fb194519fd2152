"""Thesis Table 6.4 reproduced by `kite sim` (AUTO, the thesis's Chapter 6 heuristic), with the thesis's own
checks: per row mechanical and electrical power, efficiency, reel-out speed and tension, cycle and phase
durations, the pitch in the steady reel-outs, the near-square-wave current of 6.2, and the efficiency bound
of the winch (kite_sim.efficiency_bound) against which the thesis's efficiencies are held.

Writes docs/benchmarks/table64.json and docs/img/controller-table64-reelout.png (our reel-out speed and
tension against the slowest reel-out the thesis's efficiency allows). docs/sim.md ("What the thesis says and
what we get") and docs/perf/controller.md carry the figures. Run from the repo root with env.sh sourced:
    python benchmarks/bench_table64.py [--duration S] [--jobs N]
Each row is a deterministic headless kite_tools.batch.run.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from kite_sim.efficiency_bound import best_reel_out, peak_efficiency, reel_out_efficiency
from kite_sim.scenario import load_scenario
from kite_tools.batch import controller_settings, run

# label, scenario, overrides, Table 6.4: mech W, elec W, efficiency
ROWS = [
    ('6.2 (22 m/s, GR 3.43, 5/20 A, 1 deg)', 'thesis-6.2', [], 111, 70, 0.63),
    ('6.4 (22 m/s, GR 2, 5/20 A, 1 deg)', 'thesis-6.4c',
     ['controller.cycle.deploy_current_a=20', 'controller.cycle.retrieve_current_a=5',
      'controller.cycle.pitch_retrieve_deg=1'], 65, 40,
     0.61),
    ('6.4c (22 m/s, GR 2, 3/25 A, -3 deg)', 'thesis-6.4c', [], 130, 80, 0.62),
    ('6.5b (20 m/s, GR 2, 5/20 A, 1 deg)', 'thesis-6.5b', [], 70, 37, 0.53),
    ('6.5e (25 m/s, GR 2, 5/25 A, -5 deg)', 'thesis-6.5e', [], 184, 121, 0.65),
]
TABLE_6_3_K_E = 0.04434      # Table 6.3 (K_t 0.0491 beside it); we use K_e = K_t = 0.0491 (eq 9.4-9.5)
FIGURE = 'docs/img/controller-table64-reelout.png'
SETTLE_S = 5.0               # pitch in the steady reel-out: from this long after each reel-out starts
REEL_OUT, REEL_IN = 1, 2


def _phase_runs(t, phase, start_t):
    """[(phase, start, end)] of the relay's phases after start_t."""
    runs, cur, t0 = [], None, None
    for ti, ph in zip(t, phase, strict=True):
        if ti < start_t:
            continue
        if ph != cur:
            if cur is not None:
                runs.append((cur, t0, ti))
            cur, t0 = ph, ti
    return runs


def _motor(m):
    return m.k_e_vs_per_rad, m.k_t_nm_per_a, m.resistance_ohm, m.friction_nms_per_rad


def implied_speed_mps(wp, i: float, efficiency: float) -> float:
    """The slowest steady reel-out at the deploy current i whose efficiency reaches the thesis's (our motor, with
    friction; the reel-in's cost left out, so a lower bound)."""
    ke, kt, r, b = _motor(wp.main)
    best = best_reel_out(ke, kt, r, b, i, wp.main.v_max_v)
    lo, hi = r * i / ke, best.motor_speed_radps
    if best.efficiency < efficiency:
        return math.nan
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if reel_out_efficiency(ke, kt, r, b, i, mid) < efficiency else (lo, mid)
    return hi / wp.k


def row(job) -> dict:
    (label, scenario, overrides, mech_w, elec_w, eff), duration = job
    t0 = time.perf_counter()
    r = run(scenario, duration, overrides, keep_trace=True)
    sm, tr = r.summary, r.trace
    sc = load_scenario(scenario, overrides)
    s, wp, lim = controller_settings(sc), sc.winch_params(), sc.autopilot_gains().surface_limit_rad
    start = r.cycles[0].start_time_s + r.cycles[0].duration_s if r.cycles else math.inf
    runs = _phase_runs(tr['t'], tr['phase'], start)
    out_d = [b - a for ph, a, b in runs if ph == REEL_OUT]
    in_d = [b - a for ph, a, b in runs if ph == REEL_IN]
    speeds, tensions, pitch_err, sat, i_sq, n_out, i_in_sq, n_in = [], [], [], 0, 0, 0, 0, 0
    energy = {REEL_OUT: [0.0, 0.0], REEL_IN: [0.0, 0.0]}     # phase -> [mech J, generated elec J]
    end = start + sum(c.duration_s for c in r.cycles[1:])
    dt = tr['t'][1] - tr['t'][0]
    pts, last = [], -1e9
    for k, t in enumerate(tr['t']):
        if t < start:
            continue
        ph = tr['phase'][k]
        if ph in energy and t < end:
            energy[ph][0] += tr['tension'][k] * tr['speed'][k] * dt
            energy[ph][1] -= tr['main_v'][k] * tr['main_i'][k] * dt
        if ph == REEL_OUT:
            n_out += 1
            speeds.append(tr['speed'][k])
            tensions.append(tr['tension'][k])
            i_sq += abs(tr['main_i'][k] + s.cycle.deploy_current_a) <= 0.1 * s.cycle.deploy_current_a
            if t - last >= 0.5:
                pts.append((round(tr['speed'][k], 3), round(tr['tension'][k], 1)))
                last = t
            if any(a + SETTLE_S <= t < b for p, a, b in runs if p == REEL_OUT):
                pitch_err.append(abs(math.degrees(tr['pitch'][k] - tr['pitch_sp'][k])))
                sat += abs(tr['elevator'][k]) >= lim - 1e-6
        elif ph == REEL_IN:
            n_in += 1
            i_in_sq += abs(tr['main_i'][k] + s.cycle.retrieve_current_a) <= 1.0
    ke, kt, rr, b = _motor(wp.main)
    i_d, v_max, k = s.cycle.deploy_current_a, wp.main.v_max_v, wp.k
    ours_bound = best_reel_out(ke, kt, rr, b, i_d, v_max)
    thesis_bound = best_reel_out(TABLE_6_3_K_E, kt, rr, b, i_d, v_max)
    v_med = statistics.median(speeds) if speeds else math.nan
    pe = sorted(pitch_err)
    return {
        'label': label, 'scenario': scenario, 'overrides': overrides, 'wall_s': time.perf_counter() - t0,
        'thesis_mech_w': mech_w, 'thesis_elec_w': elec_w, 'thesis_efficiency': eff,
        'cycles': sm['cycles'], 'mech_w': sm['mean_mech_power_w'], 'elec_w': sm['mean_elec_power_w'],
        'efficiency': sm['efficiency'], 'elec_ratio_to_thesis': sm['mean_elec_power_w'] / elec_w,
        'mech_ratio_to_thesis': sm['mean_mech_power_w'] / mech_w,
        'cycle_s': sm['cycle_duration_s'], 'reel_out_s': statistics.mean(out_d) if out_d else None,
        'reel_in_s': statistics.mean(in_d) if in_d else None,
        'reel_out_speed_median_mps': v_med,
        'reel_out_tension_median_n': statistics.median(tensions) if tensions else None,
        'pitch_error_median_deg': pe[len(pe) // 2] if pe else None,
        'pitch_error_p95_deg': pe[int(0.95 * (len(pe) - 1))] if pe else None,
        'elevator_saturated_fraction': sat / len(pe) if pe else None,
        'reel_out_at_deploy_current_fraction': i_sq / n_out if n_out else None,
        'reel_in_at_retrieve_current_fraction': i_in_sq / n_in if n_in else None,
        'slack_s': sm['slack_time_s'], 'stalled': sm['stalled'], 'crashed': sm['crashed'],
        'eff_bound_ours': ours_bound.efficiency, 'eff_bound_ours_speed_mps': ours_bound.motor_speed_radps / k,
        'eff_bound_table_6_3': thesis_bound.efficiency,
        'eff_bound_table_6_3_speed_mps': thesis_bound.motor_speed_radps / k,
        'eff_at_our_median_speed': reel_out_efficiency(ke, kt, rr, b, i_d, v_med * k),
        'implied_reel_out_speed_mps': implied_speed_mps(wp, i_d, eff),
        'deploy_tension_n': k * kt * i_d, 'reel_out_points': pts,
        'reel_out_efficiency': energy[REEL_OUT][1] / energy[REEL_OUT][0] if energy[REEL_OUT][0] > 0 else None,
        'reel_out_mech_j_per_cycle': energy[REEL_OUT][0] / max(1, sm['cycles']),
        'reel_in_mech_j_per_cycle': energy[REEL_IN][0] / max(1, sm['cycles']),
        'reel_in_elec_j_per_cycle': energy[REEL_IN][1] / max(1, sm['cycles']),
        # the reel-in's mechanical work as a share x of the reel-out's: a cycle reaches at most
        # (eta_out - x) / (1 - x) with a lossless reel-in, so the thesis's efficiency needs x at most this
        'reel_in_share': -energy[REEL_IN][0] / energy[REEL_OUT][0] if energy[REEL_OUT][0] > 0 else None,
        'max_reel_in_share_table_6_3': (thesis_bound.efficiency - eff) / (1.0 - eff),
        'max_reel_in_share_ours': (ours_bound.efficiency - eff) / (1.0 - eff),
    }


def figure(rows: list, path: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 5))
    for r, colour in zip(rows, ('C0', 'C4', 'C1', 'C2', 'C3'), strict=False):
        pts = r['reel_out_points']
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=6, color=colour, alpha=0.35,
                   label=f"{r['label']}: ours ({r['elec_w']:.0f} W elec.)")
        if math.isfinite(r['implied_reel_out_speed_mps']):
            ax.scatter([r['implied_reel_out_speed_mps']], [r['deploy_tension_n']], s=120, marker='X', color=colour,
                       edgecolor='k',
                       label=f"thesis {r['thesis_elec_w']} W, {r['thesis_efficiency']:.0%}: slowest reel-out")
    ax.set_xlabel('cable speed during reel-out, m/s (+ pay-out)')
    ax.set_ylabel('tether tension, N')
    ax.set_title("Table 6.4: our AUTO reel-out against the slowest one the thesis's efficiency allows")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=6, loc='best')
    fig.tight_layout()
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=600.0)
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--out', default='docs/benchmarks/table64.json')
    a = ap.parse_args()
    t0, load_before = time.perf_counter(), os.getloadavg()
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(row, [(r, a.duration) for r in ROWS]))
    figure(rows, FIGURE)
    m = load_scenario('thesis-6.2').winch_params().main
    ke, kt, rr, b = _motor(m)
    peaks = {lab: peak_efficiency(k_e, kt, rr, b, m.v_max_v, m.i_peak_a).__dict__
             for lab, k_e in (('ours', ke), ('table_6_3', TABLE_6_3_K_E))}
    doc = {'what': 'Table 6.4 reproduced in kite sim (AUTO), with the thesis checks',
           'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'duration_s': a.duration,
           'load_average_before': load_before, 'load_average_after': os.getloadavg(),
           'wall_s': time.perf_counter() - t0, 'figure': FIGURE, 'winch_peak_efficiency': peaks,
           'rows': [{k: v for k, v in r.items() if k != 'reel_out_points'} for r in rows]}
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=1, default=str)
    for r in rows:
        print(f"{r['label']}: mech {r['mech_w']:.0f} W ({r['thesis_mech_w']}), elec {r['elec_w']:.1f} W "
              f"({r['thesis_elec_w']}, x{r['elec_ratio_to_thesis']:.2f}), eff {r['efficiency']:.0%} "
              f"({r['thesis_efficiency']:.0%}; bound {r['eff_bound_ours']:.0%} ours, {r['eff_bound_table_6_3']:.0%} "
              f"Table 6.3), out/in {r['reel_out_s']:.0f}/{r['reel_in_s']:.0f} s, "
              f"v {r['reel_out_speed_median_mps']:.2f} "
              f"m/s at {r['reel_out_tension_median_n']:.0f} N (implied >= {r['implied_reel_out_speed_mps']:.2f}), "
              f"pitch err p50/p95 {r['pitch_error_median_deg']:.2f}/{r['pitch_error_p95_deg']:.2f} deg, "
              f"elevator at limit {r['elevator_saturated_fraction']:.0%}, slack {r['slack_s']:.1f} s, "
              f"reel-out eff {r['reel_out_efficiency']:.0%} (at its median speed {r['eff_at_our_median_speed']:.0%}), "
              f"reel-in mech/elec {r['reel_in_mech_j_per_cycle']:.0f}/{r['reel_in_elec_j_per_cycle']:.0f} J, "
              f"current at set-point out/in {r['reel_out_at_deploy_current_fraction']:.0%}/"
              f"{r['reel_in_at_retrieve_current_fraction']:.0%}")
    print(f'wrote {a.out}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
