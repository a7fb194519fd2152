"""`kite tune` measured: ADAPTIVE's set-points tuned on thesis-6.4c at 22 and 25 m/s in the thesis's 6.9 gusts
(two training seeds, 300 s runs, 150 TPE trials per wind), selected on three more seeds and validated on five
seeds the search never saw (600 s) at 22, 23.5 (a wind it never saw) and 25 m/s against today's ADAPTIVE and
AUTO. The constraint set of the acceptance test by default (`acceptance`: no crash, stall or slack); `--variant
full` adds the rest of the issue's list (rms current <= 12.5 A; tension <= 150 N and never below 5 N over the
measured cycles), kite tune's default. Then what no slack costs today's ADAPTIVE: its reel-in tension target
raised alone (12, 18, 25, 30 N) on three of the validation seeds.

Then the schedule flown on the full graph for 5 cycles (tune_flight.py).

Writes docs/benchmarks/tune.json, docs/benchmarks/tune_<variant>_schedule.yaml (the gain schedule),
docs/benchmarks/tune_<variant>_report.md and docs/benchmarks/tune_<variant>_validation.png; the page is
docs/perf/tune.md (tune_page.py, from the JSON). Takes 30-60 minutes on 2 cores; a tune folder that is complete
is only re-read (--resume).
Run from the repo root with env.sh sourced:
    python benchmarks/bench_tune.py [--workdir DIR] [--trials N] [--variant acceptance|full ...]
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))   # tune_page.py, tune_flight.py beside this file

VARIANTS = {'full': [], 'acceptance': ['--limit', 'rms_a=1000', '--limit', 'tension_max_n=10000',
                                       '--limit', 'low_tension_s=10000']}
COMMON = ['--scenario', 'thesis-6.4c', '--wind', '22,25', '--batch', '8', '--seeds', '1,2', '--duration', '300',
          '--set', 'wind.noise_psd=[0.05,0.05,0.005]', '--workers', '2', '--no-progress']
OUT = 'docs/benchmarks'
PAGE = 'docs/perf/tune.md'


def run_variant(name: str, work: str, trials: int, extra=()) -> dict:
    out = os.path.join(work, name)
    cmd = [sys.executable, '-m', 'kite_tools.cli.main', 'tune', *COMMON, '--trials', str(trials), *VARIANTS[name],
           *extra, '--out', out] + (['--resume'] if os.path.exists(os.path.join(out, 'study.log')) else [])
    load0, t0 = os.getloadavg(), time.perf_counter()
    with open(out + '.log', 'w', encoding='utf-8') as log:
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=False).returncode
    res = {'command': ' '.join(cmd[1:]), 'rc': rc, 'wall_s': time.perf_counter() - t0, 'load_before': load0,
           'load_after': os.getloadavg(), 'resumed': '--resume' in cmd}
    if rc != 0:
        return res
    with open(os.path.join(out, 'validation.csv'), encoding='utf-8', newline='') as f:
        res['validation'] = list(csv.DictReader(f))
    with open(os.path.join(out, 'trials.csv'), encoding='utf-8', newline='') as f:
        trials_rows = list(csv.DictReader(f))
    res['trials'] = {w: {'complete': sum(1 for r in trials_rows if r['wind_mps'] == w),
                         'feasible': sum(1 for r in trials_rows if r['wind_mps'] == w and r['feasible'] == 'True')}
                     for w in sorted({r['wind_mps'] for r in trials_rows})}
    for src, dst in (('schedule.yaml', 'schedule.yaml'), ('report.md', 'report.md'),
                     ('validation.png', 'validation.png')):
        shutil.copyfile(os.path.join(out, src), os.path.join(OUT, f'tune_{name}_{dst}'))
    return res


def no_slack_price(work: str) -> list:
    """Today's ADAPTIVE with only its reel-in tension target raised, on validation seeds 101-103 (600 s)."""
    out = os.path.join(work, 'no-slack')
    cmd = [sys.executable, '-m', 'kite_tools.cli.main', 'sweep', '--scenario', 'thesis-6.4c', '--grid',
           'wind.speed_mps=22,25', '--grid', 'controller.adaptive.retrieve_tension_n=12,18,25,30', '--grid',
           'wind.seed=101,102,103', '--set', 'controller.mode=adaptive', '--set', 'wind.noise_psd=[0.05,0.05,0.005]',
           '--duration', '600', '--workers', '2', '--no-progress', '--no-plots', '--out', out]
    subprocess.run(cmd + (['--resume'] if os.path.exists(os.path.join(out, 'runs.jsonl')) else []), check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, 'sweep.csv'), encoding='utf-8', newline='') as f:
        rows = list(csv.DictReader(f))
    res = []
    for w in ('22', '25'):
        for t in ('12', '18', '25', '30'):
            rs = [r for r in rows if r['wind.speed_mps'] == w and r['controller.adaptive.retrieve_tension_n'] == t]
            res.append({'wind_mps': float(w), 'retrieve_tension_n': float(t),
                        'mean_elec_w': sum(float(r['mean_elec_power_w']) for r in rs) / len(rs),
                        'slack_s': [round(float(r['slack_time_s']), 2) for r in rs],
                        'stall_s': [round(float(r['stall_time_s']), 2) for r in rs]})
    return res


def flight(doc: dict) -> dict:
    """The first tuned schedule flown on the full graph at 22 m/s until 5 whole cycles (tune_flight.py)."""
    from tune_flight import fly
    name = next((n for n, v in doc['variants'].items() if v['rc'] == 0), None)
    if name is None:
        return {}
    res = fly(os.path.join(OUT, f'tune_{name}_schedule.yaml'), 22.0)
    res['variant'] = name
    print(f"flight of the {name} schedule: {res['whole_cycles']} whole cycles, {res['final_mode']}, "
          f"{res['mean_elec_power_w']} W, schedule applied {res['schedule_applications']} times")
    return res


def earlier(name: str) -> list:
    """The invocations before this resume (their wall time holds the search), from the last tune.json."""
    path = os.path.join(OUT, 'tune.json')
    if not os.path.exists(path):
        return []
    with open(path, encoding='utf-8') as f:
        prev = json.load(f)
    v = prev.get('variants', {}).get(name)
    if not v:
        return []
    return v.get('earlier', []) + [{'started': prev['started'], 'wall_s': v['wall_s'], 'rc': v['rc'],
                                    'load_before': v['load_before'], 'load_after': v['load_after']}]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--workdir', default='/tmp/kite-bench-tune')
    ap.add_argument('--trials', type=int, default=150)
    ap.add_argument('--variant', choices=sorted(VARIANTS), action='append', default=None)
    ap.add_argument('--stages', default='', metavar='ARGS',
                    help="kite tune's selection / validation arguments, e.g. '--select 2 --validate-seeds 101,102,103' "
                         '(a loaded machine)')
    ap.add_argument('--skip-flight', action='store_true', help='not the 5-cycle flight of the schedule')
    ap.add_argument('--skip-price', action='store_true', help="not the no-slack price of today's ADAPTIVE")
    a = ap.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    doc = {'what': 'kite tune on thesis-6.4c at 22 and 25 m/s, validated on unseen gust seeds',
           'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'started': time.strftime('%Y-%m-%d %H:%M:%S'),
           'trials_per_wind': a.trials, 'variants': {}}
    for name in a.variant or ['acceptance']:
        doc['variants'][name] = v = run_variant(name, a.workdir, a.trials, a.stages.split())
        v['earlier'] = earlier(name) if v['resumed'] else []
        print(f"{name}: rc {v['rc']}, {v['wall_s']:.0f} s, trials {v.get('trials')}")
        for r in v.get('validation', []):
            print(f"  {r['wind_mps']} m/s {r['controller']}: {float(r['mean_elec_power_w']):.1f} W, clean "
                  f"{r['clean_runs']}/{r['runs']}, every constraint {r['feasible_runs']}/{r['runs']}")
    if not a.skip_flight:
        doc['flight'] = flight(doc)
    doc['price_of_no_slack'] = [] if a.skip_price else no_slack_price(a.workdir)
    for r in doc['price_of_no_slack']:
        print(f"  ADAPTIVE, reel-in tension {r['retrieve_tension_n']} N at {r['wind_mps']} m/s: "
              f"{r['mean_elec_w']:.1f} W, slack {r['slack_s']}")
    with open(os.path.join(OUT, 'tune.json'), 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=1)
    from tune_page import write_page
    write_page(doc, PAGE)
    print(f"wrote {os.path.join(OUT, 'tune.json')} and {PAGE}")
    return 0 if all(v['rc'] == 0 for v in doc['variants'].values()) else 1


if __name__ == '__main__':
    raise SystemExit(main())
