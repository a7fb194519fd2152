"""docs/perf/tune.md from bench_tune.py's JSON (docs/benchmarks/tune.json): every figure on the page comes from
that file, so re-running the benchmark rewrites the page."""
from __future__ import annotations

from typing import Any, Dict, List


def _validation(v: Dict[str, Any]) -> List[str]:
    rows = v.get('validation', [])
    out = ['| wind m/s | controller | mean elec W (min-max over seeds) | runs without crash/stall/slack | '
           'runs meeting every constraint |', '| --- | --- | --- | --- | --- |']
    for r in rows:
        out.append(f"| {float(r['wind_mps']):g} | {r['controller']} | {float(r['mean_elec_power_w']):.1f} "
                   f"({float(r['min_elec_power_w']):.1f}-{float(r['max_elec_power_w']):.1f}) | "
                   f"{r['clean_runs']}/{r['runs']} | {r['feasible_runs']}/{r['runs']} |")
    return out


def verdicts(v: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Per validation wind: tuned against today's ADAPTIVE, and whether every tuned run was clean."""
    by = {(r['controller'], float(r['wind_mps'])): r for r in v.get('validation', [])}
    out = []
    for w in sorted({k[1] for k in by}):
        t, a = by[('tuned', w)], by[('adaptive', w)]
        tw, aw = float(t['mean_elec_power_w']), float(a['mean_elec_power_w'])
        clean = t['clean_runs'] == t['runs']
        out.append({'wind_mps': w, 'tuned_w': tw, 'adaptive_w': aw, 'clean': clean, 'beats': clean and tw > aw})
    return out


def _variant(name: str, v: Dict[str, Any]) -> List[str]:
    lines = [f'## Variant `{name}`', '', f"`kite {v['command'].split(' ', 2)[-1]}`", '',
             f"Exit code {v['rc']}, wall {v['wall_s']:.0f} s, load average (1 min) {v['load_before'][0]:.1f} before, "
             f"{v['load_after'][0]:.1f} after. Trials per wind (complete, feasible): {v.get('trials')}.", '']
    for e in v.get('earlier', []):
        lines += [f"A resume: the tune in this folder ran before, started {e['started']}: exit code {e['rc']}, wall "
                  f"{e['wall_s']:.0f} s, load {e['load_before'][0]:.1f} before, {e['load_after'][0]:.1f} after.", '']
    if v['rc'] != 0:
        return lines
    lines += ['Validation on gust seeds 101-105 (never seen by the search nor the selection), 600 s runs; 23.5 m/s '
              'was never tuned at:', '', *_validation(v), '', 'Verdict (tuned schedule against today\'s ADAPTIVE):', '']
    for x in verdicts(v):
        lines.append(f"- {x['wind_mps']:g} m/s: tuned {x['tuned_w']:.1f} W, ADAPTIVE {x['adaptive_w']:.1f} W, "
                     f"{'no' if x['clean'] else 'SOME'} crash/stall/slack in the tuned runs: "
                     f"**{'beats' if x['beats'] else 'does not beat'}**")
    return lines + ['', f'The schedule: [tune_{name}_schedule.yaml](../benchmarks/tune_{name}_schedule.yaml); the '
                    f'report kite tune wrote: [tune_{name}_report.md](../benchmarks/tune_{name}_report.md); '
                    f'figure: [tune_{name}_validation.png](../benchmarks/tune_{name}_validation.png).', '']


def _price(rows: List[Dict[str, Any]]) -> List[str]:
    if not rows:
        return []
    out = ['## What no slack costs today\'s ADAPTIVE', '', 'Only its reel-in tension target raised, seeds 101-103, '
           '600 s:', '', '| wind m/s | retrieve_tension_n | mean elec W | slack s per seed | stall s per seed |',
           '| --- | --- | --- | --- | --- |']
    out += [f"| {r['wind_mps']:g} | {r['retrieve_tension_n']:g} | {r['mean_elec_w']:.1f} | {r['slack_s']} | "
            f"{r['stall_s']} |" for r in rows]
    return out + ['']


def _flight(f: Dict[str, Any]) -> List[str]:
    if not f:
        return []
    return ['## The schedule on the full graph', '',
            f"The `{f['variant']}` schedule loaded by the controller node (`gain_schedule_file`), ADAPTIVE, sim at "
            f"{f['wind_mps']:g} m/s with gusts, every node its own process (benchmarks/tune_flight.py): loaded "
            f"{f['schedule_loaded']}, applied {f['schedule_applications']} times (at phase changes), "
            f"{f['cycles_counted']} cycles counted ({f['whole_cycles']} whole after the first), final mode "
            f"{f['final_mode']} ({f['last_reason']}), mean electrical power over the whole cycles "
            f"{f['mean_elec_power_w']} W, net {f['net_elec_energy_j']} J; {f['wall_s']:.0f} s wall, load "
            f"{f['load_average_start'][0]:.1f} -> {f['load_average_end'][0]:.1f}.", '',
            'Controller log: ' + '; '.join(f'`{ln.strip()[-160:]}`' for ln in f['schedule_log'][:2]), '']


def write_page(doc: Dict[str, Any], path: str) -> None:
    lines = ['# `kite tune` measured (benchmarks/bench_tune.py)', '',
             f"Written by `python benchmarks/bench_tune.py` from docs/benchmarks/tune.json ({doc['started']}, "
             f"{doc['machine']}, {doc['trials_per_wind']} trials per wind); how to run a tune: "
             '[docs/sweep.md](../sweep.md#kite-tune-set-points-per-wind).', '']
    for name, v in doc['variants'].items():
        lines += _variant(name, v)
    lines += _flight(doc.get('flight', {})) + _price(doc.get('price_of_no_slack', []))
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines))
