"""docs/perf/sweep.md from bench_sweep.py's JSON (docs/benchmarks/sweep.json): every figure on the page comes
from that file, so re-running the benchmark rewrites the page."""
from __future__ import annotations

from statistics import mean
from typing import Any, Dict, List


def _load(r: Dict[str, Any]) -> str:
    return f"{r['load_before'][0]:.1f} -> {r['load_after'][0]:.1f}"


def _local(doc: Dict[str, Any]) -> List[str]:
    loc, pool = doc['local'], doc['process_pool_2']
    w1, w2 = loc['workers_1'], loc['workers_2']
    verdict = 'holds' if loc['ratio_2_to_1'] <= 0.6 else 'does NOT hold'
    return ['## The issue\'s sweep: 2 workers against 1', '', f"`{doc['command']} --workers N --out DIR`, one run "
            f"each, started {doc['started']} on {doc['machine']}:", '',
            '| engine | wall s | rows | workers seen | sum of the runs\' own wall s | load avg (1 min) before -> after '
            '| CPU busy | CPU steal |', '| --- | --- | --- | --- | --- | --- | --- | --- |',
            *[f"| local cluster, --workers {n} | {w['wall_s']:.1f} | {w['rows']} | {w['workers_seen']} | "
              f"{w['run_wall_sum_s']:.1f} | {_load(w)} | {w['cpu_busy_fraction']:.0%} | {w['cpu_steal_fraction']:.0%} |"
              for n, w in ((1, w1), (2, w2))],
            f"| bare process pool of 2 (no Dask) | {pool['wall_s']:.1f} | 10 | 2 | | {_load(pool)} | | "
            f"{pool['cpu_steal_fraction']:.0%} |", '',
            f"Ratio 2 workers / 1 worker: **{loc['ratio_2_to_1']:.2f}** (the acceptance asks <= 0.6: it {verdict} "
            f"in this run). Tables of 1 and 2 workers identical (but the git_commit column): "
            f"**{loc['tables_identical']}**; code states seen: {', '.join(loc['code_states'])}. Power-curve PNG "
            f"written: {w2['power_curve_png']}. The process pool's powers equal Dask's: "
            f"{pool['same_powers_as_dask']}. The machine's 2 cores are shared with other agents: the load average "
            'above is what they and this benchmark added.', '']


def _others(doc: Dict[str, Any]) -> List[str]:
    ext, res = doc['external_scheduler'], doc['resume']
    lines = ['## A `dask scheduler` and two `dask worker` processes on localhost', '']
    if 'error' in ext:
        lines += [f"Not measured: {ext['error']}.", '']
    else:
        lines += [f"Wall {ext['wall_s']:.1f} s, load {_load(ext)}, {ext['workers_seen']} workers seen in the journal. "
                  f"Table identical (but git_commit) to --workers 1's: **{ext['table_identical_to_local']}** (code "
                  f"states {', '.join(ext['code_states'])}); to --workers 2's: "
                  f"**{ext.get('table_identical_to_local_2')}** (code states "
                  f"{', '.join(ext.get('code_states_with_local_2', []))}).", '']
    lines += ['## Interrupt and `--resume`', '',
              f"SIGINT once 3 rows were journalled: exit code {res['interrupted_rc']}, "
              f"{res['rows_before_resume']} rows in the journal. The resume: `{res['resume_line']}` "
              f"({res['resume']['wall_s']:.1f} s). Journal entries after: {res['journal_entries_after']}, "
              f"distinct rows {res['distinct_rows']}; table identical to the scheduler sweep's: "
              f"**{res['table_identical_to_uninterrupted']}** (code states {', '.join(res.get('code_states', []))}).",
              '', 'A comparison between two code states is only a test of the engine where the change between them '
              'did not touch what the runs execute (the lead edits the controller while these run).', '']
    return lines


def _f(xs, fmt='.1f') -> str:
    xs = [x for x in xs if x is not None]
    return format(mean(xs), fmt) if xs else 'n/a'


def _curve(doc: Dict[str, Any]) -> List[str]:
    c = doc.get('power_curve')
    if not c:
        return []
    lines = ['## The power curve of today\'s controller', '',
             f"{c['rows']} runs, started {c.get('started', 'before this JSON (carried over)')}, "
             f"{c['wall_s']:.0f} s wall "
             "on --workers 2 "
             f"(load {_load(c)}); figures "
             '[sweep_power_curve.png](../benchmarks/sweep_power_curve.png), '
             '[sweep_safety.png](../benchmarks/sweep_safety.png), '
             '[sweep_cycle_time.png](../benchmarks/sweep_cycle_time.png). Means over the three gust seeds:', '',
             '| wind m/s | mode | elec W | mech W | slack s | stall s | runs crashed | cycle s |',
             '| --- | --- | --- | --- | --- | --- | --- | --- |']
    keys = sorted(c['by_wind'], key=lambda k: (float(k.split('@')[1]), k))
    for k in keys:
        d = c['by_wind'][k]
        mode, wind = k.split('@')
        lines.append(f"| {wind} | {mode} | {_f(d['elec_w'])} | {_f(d['mech_w'])} | {_f(d['slack_s'], '.2f')} | "
                     f"{_f(d['stall_s'], '.2f')} | {sum(d['crashed'])}/{len(d['crashed'])} | {_f(d['cycle_s'])} |")
    return lines + ['']


def write_page(doc: Dict[str, Any], path: str) -> None:
    lines = ['# `kite sweep` measured (benchmarks/bench_sweep.py)', '',
             'Written by `python benchmarks/bench_sweep.py` from docs/benchmarks/sweep.json; how to run a sweep: '
             '[docs/sweep.md](../sweep.md).', '', *_local(doc), *_others(doc), *_curve(doc)]
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines))


if __name__ == '__main__':     # the page again from the JSON, without running anything
    import json
    import sys
    src, dst = (sys.argv[1:] + ['docs/benchmarks/sweep.json', 'docs/perf/sweep.md'][len(sys.argv) - 1:])[:2]
    with open(src, encoding='utf-8') as f:
        write_page(json.load(f), dst)
