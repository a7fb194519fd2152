"""The batch loop's speed (issue 20 item 2): `kite sim --scenario thesis-6.2 --duration 300` real-time factor,
against an older commit's code measured in the same run, and proof that no batch result changed.

Run from the repo root with env.sh sourced:
    python benchmarks/bench_batch.py [--baseline REV] [--repeats N] [--out docs/benchmarks/batch.json]
The baseline's src/ is exported with `git archive` into a temporary folder; every case runs in its own
subprocess for both trees, alternating, so both see the same machine. Each case writes its summary (without
the real-time factor), a hash of its trace and its cycles, and its CPU and wall time. The figures: CPU and
wall real-time factor of each tree, best of the repeats, and whether each case's result is identical.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ('kite_model', 'kite_sim', 'kite_control', 'kite_tools', 'kite_common')
HEADLINE = ('thesis-6.2, AUTO, lag (kite sim default)', 'thesis-6.2', [], 300.0)
# the result checks: both modes, both estimators, noise and gusts, another gear, another airframe
CASES = [
    HEADLINE,
    ('thesis-6.4c, ADAPTIVE, Kalman', 'thesis-6.4c', ['controller.mode=adaptive', 'estimator=kalman'], 300.0),
    ('gusty, ADAPTIVE, lag', 'gusty', ['controller.mode=adaptive'], 120.0),
    ('thesis-6.5b, AUTO, Kalman, noise', 'thesis-6.5b',
     ['estimator=kalman', 'wind.noise_psd=[0.05,0.05,0.005]', 'wind.seed=3'], 120.0),
    ('thesis-6.4c, Spirit 100, ADAPTIVE', 'thesis-6.4c', ['controller.mode=adaptive', 'glider.preset=spirit100'],
     120.0),
]
WORKER = r'''
import hashlib, json, sys, time
from kite_tools.batch import run
scenario, duration, overrides = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
trace = sys.argv[4] == 'trace'      # the trace's hash (a second run), or the timing as `kite sim` runs
c0, w0 = time.process_time(), time.perf_counter()
r = run(scenario, duration, overrides, keep_trace=trace)
cpu, wall = time.process_time() - c0, time.perf_counter() - w0
summary = {k: v for k, v in r.summary.items() if k != 'realtime_factor'}
digest = hashlib.sha256(repr((sorted(r.trace.items()), [vars(c) for c in r.cycles])).encode()).hexdigest()
print(json.dumps({'summary': summary, 'sha256': digest, 'cpu_s': cpu, 'wall_s': wall}, default=str))
'''


def export_tree(rev: str, into: Path) -> Path:
    """The baseline's src/ as plain files (no build needed: the batch is pure Python)."""
    tar = into / 'src.tar'
    subprocess.run(['git', '-C', str(ROOT), 'archive', '--format=tar', '-o', str(tar), rev, 'src'], check=True)
    with tarfile.open(tar) as t:
        t.extractall(into / 'tree', filter='data')
    return into / 'tree' / 'src'


def run_case(src: Path, scenario: str, overrides, duration: float, trace: bool = False) -> dict:
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join([str(src / p) for p in PACKAGES] + [env.get('PYTHONPATH', '')])
    out = subprocess.run([sys.executable, '-c', WORKER, scenario, str(duration), json.dumps(overrides),
                          'trace' if trace else 'time'],
                         env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f'{scenario} {overrides} failed under {src}:\n{out.stderr[-2000:]}')
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--baseline', default='4c2cc02',
                    help='the older commit measured beside HEAD (one with the same model and laws: identity check)')
    ap.add_argument('--repeats', type=int, default=3, help='runs of each case per tree (best CPU kept)')
    ap.add_argument('--out', default=str(ROOT / 'docs' / 'benchmarks' / 'batch.json'))
    ap.add_argument('--page', default=str(ROOT / 'docs' / 'perf' / 'batch.md'), help="the table ('' for none)")
    a = ap.parse_args()
    head = subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'], capture_output=True,
                          text=True, check=True).stdout.strip()
    load_before, t0 = os.getloadavg(), time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix='kite-bench-batch-') as tmp:
        trees = {'new': ROOT / 'src', 'old': export_tree(a.baseline, Path(tmp))}
        for label, scenario, overrides, duration in CASES:
            runs = {'new': [], 'old': []}
            for _ in range(a.repeats):
                for which in ('old', 'new'):
                    runs[which].append(run_case(trees[which], scenario, overrides, duration))
            traced = [run_case(trees[w], scenario, overrides, duration, trace=True) for w in ('old', 'new')]
            best = {k: min(v, key=lambda r: r['cpu_s']) for k, v in runs.items()}
            same = (all(r['summary'] == runs['old'][0]['summary'] and r['sha256'] == runs['old'][0]['sha256']
                        for r in runs['old'] + runs['new'])
                    and traced[0]['summary'] == traced[1]['summary'] and traced[0]['sha256'] == traced[1]['sha256'])
            row = {'case': label, 'scenario': scenario, 'overrides': overrides, 'duration_s': duration,
                   'identical': same}
            for which in ('old', 'new'):
                row[f'{which}_cpu_factor'] = duration / best[which]['cpu_s']
                row[f'{which}_wall_factor'] = duration / min(r['wall_s'] for r in runs[which])
            row['speed_up_cpu'] = row['new_cpu_factor'] / row['old_cpu_factor']
            rows.append(row)
            print(f"{label}: new {row['new_cpu_factor']:.0f}x CPU / {row['new_wall_factor']:.0f}x wall, old "
                  f"{row['old_cpu_factor']:.0f}x / {row['old_wall_factor']:.0f}x, {row['speed_up_cpu']:.2f}x, "
                  f"results {'identical' if same else 'DIFFERENT'}", flush=True)
    doc = {'what': 'batch loop real-time factor (kite_tools.batch.run), HEAD against a baseline in one run',
           'head': head, 'baseline': a.baseline, 'repeats': a.repeats,
           'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'date': time.strftime('%Y-%m-%d %H:%M:%S'),
           'load_average_before': load_before, 'load_average_after': os.getloadavg(),
           'wall_s': time.perf_counter() - t0, 'rows': rows}
    Path(a.out).write_text(json.dumps(doc, indent=1) + '\n')
    if a.page:
        Path(a.page).write_text(page(doc))
    return 0 if all(r['identical'] for r in rows) else 1


def page(doc: dict) -> str:
    """docs/perf/batch.md from the run's JSON."""
    lines = ['# The batch loop (`kite sim`) measured', '',
             f"Written by `python benchmarks/bench_batch.py` from docs/benchmarks/batch.json ({doc['date']}, "
             f"{doc['machine']}, load average {doc['load_average_before'][0]:.1f} before and "
             f"{doc['load_average_after'][0]:.1f} after, {doc['wall_s']:.0f} s). HEAD {doc['head']} against "
             f"{doc['baseline']}, each case in its own process, the two trees alternating, best of "
             f"{doc['repeats']} by CPU time; `identical`: the summary (all but the real-time factor) and a hash of "
             'the trace and the cycles are the same in every run of both trees.', '',
             '| case | s | HEAD CPU x | HEAD wall x | baseline CPU x | baseline wall x | HEAD / baseline | identical |',
             '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for r in doc['rows']:
        lines.append(f"| {r['case']} | {r['duration_s']:.0f} | {r['new_cpu_factor']:.0f} | {r['new_wall_factor']:.0f} | "
                     f"{r['old_cpu_factor']:.0f} | {r['old_wall_factor']:.0f} | {r['speed_up_cpu']:.2f} | "
                     f"{'yes' if r['identical'] else '**no**'} |")
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    sys.exit(main())
