"""The comparison on what the tuning did not see: the schedule (its values at each wind, as overrides of a batch
run), today's ADAPTIVE and AUTO, each at the validation winds (the tuned ones and between them) on validation
gust seeds, at the validation duration. The runs are a sweep (DIR/validation/); the report is DIR/report.md,
DIR/validation.csv (one row per controller and wind) and DIR/validation.png.
"""
from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from kite_tools.sweep.cases import Case
from kite_tools.sweep.core import run_sweep
from kite_tools.sweep.table import write_csv
from kite_tools.tune import objective
from kite_tools.tune.study import TuneSpec, run_case_for

LABELS = ('tuned', 'adaptive', 'auto')


def validation_cases(spec: TuneSpec, schedule, winds: Sequence[float], seeds: Sequence[int],
                     duration_s: Optional[float]) -> Tuple[List[Case], List[Tuple[str, float]]]:
    cases, owner = [], []
    for w in winds:
        for s in seeds:
            for label in LABELS:
                values = schedule.at(w) if label == 'tuned' else {}
                mode = 'auto' if label == 'auto' else spec.mode
                cases.append(run_case_for(spec, w, s, values, len(cases), duration_s, mode))
                owner.append((label, w))
    return cases, owner


def _worst(runs: Sequence[Mapping[str, Any]], key: str) -> float:
    vals = [objective.number(r, key) for r in runs]
    vals = [v for v in vals if v == v]
    return max(vals) if vals else float('nan')


def summarise(label: str, wind: float, runs: Sequence[Mapping[str, Any]], lim) -> Dict[str, Any]:
    """One controller at one wind over its seeds: powers, how many runs were clean (no crash, stall, slack) and
    met every constraint, and the worst figure of each constraint."""
    power, _ = objective.score(runs, lim)
    elec = [objective.number(r, 'mean_elec_power_w') for r in runs]
    per = [objective.run_constraints(r, lim) for r in runs]
    worst = {out: _worst(runs, key) for out, key in (
        ('slack_s_max', 'slack_time_s'), ('stall_s_max', 'stall_time_s'), ('rms_a_max', 'in_cycles.main_current_rms_a'),
        ('tension_max_n', 'in_cycles.max_tension_n'), ('below_5n_s_max', 'in_cycles.tension_below_5n_s'),
        ('aero_out_s_max', 'aero_out_of_range_s'))}
    return {'controller': label, 'wind_mps': wind, 'runs': len(runs), 'mean_elec_power_w': power,
            'min_elec_power_w': min(elec), 'max_elec_power_w': max(elec),
            'mean_mech_power_w': sum(objective.number(r, 'mean_mech_power_w') for r in runs) / len(runs),
            'clean_runs': sum(1 for c in per if c['unsafe_s'] <= 0),
            'feasible_runs': sum(1 for c in per if objective.feasible(c)),
            'crashed_runs': sum(1 for r in runs if r.get('crashed')), **worst}


def validate(client, spec: TuneSpec, schedule, winds, seeds, duration_s, out_dir: str,
             progress: bool = True) -> List[Dict[str, Any]]:
    cases, owner = validation_cases(spec, schedule, winds, seeds, duration_s)
    out = run_sweep(cases, os.path.join(out_dir, 'validation'), client=client, resume=True, progress=progress,
                    figures=False)
    by_id = {r['case_id']: r for r in out.rows}
    groups: Dict[Tuple[str, float], list] = {}
    for c, o in zip(cases, owner, strict=True):
        groups.setdefault(o, []).append(by_id[c.case_id])
    rows = [summarise(label, w, groups[(label, w)], spec.limits) for w in winds for label in LABELS]
    write_csv(os.path.join(out_dir, 'validation.csv'), rows, lead=())
    return rows


def figure(path: str, rows: Sequence[Mapping[str, Any]], tuned_winds: Sequence[float]) -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 5))
    for i, label in enumerate(LABELS):
        pts = sorted((r['wind_mps'], r) for r in rows if r['controller'] == label)
        xs, ys = [p[0] for p in pts], [p[1]['mean_elec_power_w'] for p in pts]
        err = [[y - p[1]['min_elec_power_w'] for y, p in zip(ys, pts, strict=True)],
               [p[1]['max_elec_power_w'] - y for y, p in zip(ys, pts, strict=True)]]
        ax.errorbar(xs, ys, yerr=err, color=f'C{i}', capsize=3, label=label.upper() if label != 'tuned' else
                    'tuned schedule')
        for x, p in pts:
            ok = p['clean_runs'] == p['runs']
            ax.plot([x], [p['mean_elec_power_w']], 'o', color=f'C{i}', markerfacecolor=f'C{i}' if ok else 'none')
    for w in tuned_winds:
        ax.axvline(w, color='0.8', linewidth=0.8, zorder=0)
    ax.set_xlabel('wind speed, m/s (grey: the winds tuned at)')
    ax.set_ylabel('mean electrical power, W (range over the seeds)')
    ax.set_title('Validation on unseen gust seeds (hollow: crash, stall or slack in a run)')
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
