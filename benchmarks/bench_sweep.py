"""`kite sweep` on Dask, measured: the issue's 10-row sweep (thesis-6.4c at 18-28 m/s, AUTO and ADAPTIVE) with
--workers 1 and --workers 2 (the command's wall time, one run each, with the load average and the CPU steal
around it), the same sweep on a `dask scheduler` + two `dask worker` processes on localhost (identical table?),
an interrupt (SIGINT once 3 rows are in) and --resume (how many rows ran again; its table against the
scheduler's), the same 10 runs on a bare process pool of 2 (what Dask costs), and the power curve of today's
controller for docs/sweep.md (14-30 m/s, AUTO and ADAPTIVE, three gust seeds of the thesis's 6.9 noise).

Writes docs/benchmarks/sweep.json and the power curve's figures docs/benchmarks/sweep_*.png; the page is
docs/perf/sweep.md (written from the JSON by sweep_page.py). Run from the repo root with env.sh sourced:
    python benchmarks/bench_sweep.py [--skip-curve] [--workdir DIR]
Others edit src/ while this runs: every table comparison says which code states (git_commit) its two sides had;
tables of two code states may differ where the change touched what they ran.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))   # sweep_page.py beside this file

ISSUE_GRID = ['--scenario', 'thesis-6.4c', '--grid', 'wind.speed_mps=18,20,22,25,28',
              '--grid', 'controller.mode=auto,adaptive']
CURVE_GRID = ['--scenario', 'thesis-6.4c', '--grid', 'wind.speed_mps=14:30:1',
              '--grid', 'controller.mode=auto,adaptive', '--grid', 'wind.seed=1,2,3',
              '--set', 'wind.noise_psd=[0.05,0.05,0.005]']
OUT_JSON = 'docs/benchmarks/sweep.json'
PAGE = 'docs/perf/sweep.md'
FIGURES = {'power_curve.png': 'docs/benchmarks/sweep_power_curve.png', 'safety.png': 'docs/benchmarks/sweep_safety.png',
           'cycle_time.png': 'docs/benchmarks/sweep_cycle_time.png'}
KITE = [sys.executable, '-m', 'kite_tools.cli.main']     # `kite`, from whichever tree is on the path
DASK = os.path.join(os.path.dirname(sys.executable), 'dask')


def cpu_times():
    """(busy, steal, total) jiffies of all CPUs from /proc/stat."""
    with open('/proc/stat', encoding='ascii') as f:
        v = [int(x) for x in f.readline().split()[1:]]
    idle, steal = v[3] + v[4], v[7] if len(v) > 7 else 0
    return sum(v) - idle, steal, sum(v)


def timed(cmd, log_path):
    """Run a command; its wall time, exit code, the load average before/after and the CPU share others used."""
    load0, c0, t0 = os.getloadavg(), cpu_times(), time.perf_counter()
    with open(log_path, 'w', encoding='utf-8') as log:
        rc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, check=False).returncode
    wall, c1 = time.perf_counter() - t0, cpu_times()
    total = max(1, c1[2] - c0[2])
    return {'wall_s': wall, 'rc': rc, 'load_before': load0, 'load_after': os.getloadavg(),
            'cpu_busy_fraction': (c1[0] - c0[0]) / total, 'cpu_steal_fraction': (c1[1] - c0[1]) / total}


def journal(out_dir):
    with open(os.path.join(out_dir, 'runs.jsonl'), encoding='utf-8') as f:
        return [json.loads(line) for line in f]


def table(out_dir):
    """The table's rows but the git_commit column (provenance: others edit src/ while this runs, and the column
    carries a hash of the uncommitted change); the commits are compared apart (commits())."""
    from kite_tools.sweep.table import read_csv
    rows = read_csv(os.path.join(out_dir, 'sweep.csv'))
    for r in rows:
        r.pop('git_commit')
    return rows


def commits(*out_dirs):
    from kite_tools.sweep.table import read_csv
    return sorted({r['git_commit'] for d in out_dirs for r in read_csv(os.path.join(d, 'sweep.csv'))})


def local_ratio(work):
    res = {}
    for n in (1, 2):
        out = os.path.join(work, f'w{n}')
        res[f'workers_{n}'] = timed([*KITE, 'sweep', *ISSUE_GRID, '--workers', str(n), '--out', out, '--no-progress',
                                     '--fresh'],
                                    out + '.log')
        runs = journal(out)
        res[f'workers_{n}'].update(rows=len(runs), run_wall_sum_s=sum(e['wall_s'] for e in runs),
                                   workers_seen=len({e['worker'] for e in runs}),
                                   power_curve_png=os.path.exists(os.path.join(out, 'power_curve.png')))
    res['ratio_2_to_1'] = res['workers_2']['wall_s'] / res['workers_1']['wall_s']
    res['tables_identical'] = table(os.path.join(work, 'w1')) == table(os.path.join(work, 'w2'))
    res['code_states'] = commits(os.path.join(work, 'w1'), os.path.join(work, 'w2'))
    return res


def process_pool(work):
    """The same 10 runs on a bare concurrent.futures process pool of 2 (no Dask, no journal, no figures): what the
    engine costs beside the runs themselves."""
    from concurrent.futures import ProcessPoolExecutor

    from kite_tools.sweep.cases import build_cases
    from kite_tools.sweep.runner import run_case
    cases = build_cases('thesis-6.4c', [ISSUE_GRID[3], ISSUE_GRID[5]])
    load0, c0, t0 = os.getloadavg(), cpu_times(), time.perf_counter()
    with ProcessPoolExecutor(2) as ex:
        rows = [r.row for r in ex.map(run_case, cases)]
    wall, c1 = time.perf_counter() - t0, cpu_times()
    total = max(1, c1[2] - c0[2])
    from kite_tools.sweep.table import read_csv
    dask_rows = read_csv(os.path.join(work, 'w2', 'sweep.csv'))
    same = all(repr(r['mean_elec_power_w']) == d['mean_elec_power_w'] for r, d in zip(rows, dask_rows, strict=True))
    return {'wall_s': wall, 'load_before': load0, 'load_after': os.getloadavg(),
            'cpu_steal_fraction': (c1[1] - c0[1]) / total, 'same_powers_as_dask': same}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _wait_workers(address: str, n: int, timeout_s: float) -> bool:
    from dask.distributed import Client
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            with Client(address, timeout='2s') as c:
                if len(c.scheduler_info(n_workers=-1)['workers']) >= n:
                    return True
        except OSError:
            pass
        time.sleep(0.5)
    return False


def external(work):
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    procs = [subprocess.Popen([DASK, 'scheduler', '--host', '127.0.0.1', '--port', str(port), '--no-dashboard'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs += [subprocess.Popen([DASK, 'worker', address, '--nthreads', '1', '--no-dashboard'],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        if not _wait_workers(address, 2, 90.0):
            return {'error': 'the two dask workers did not register in 90 s'}
        out = os.path.join(work, 'ext')
        res = timed([*KITE, 'sweep', *ISSUE_GRID, '--scheduler', address, '--out', out, '--no-progress',
                    '--fresh'], out + '.log')
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                p.kill()
    res.update(workers_seen=len({e['worker'] for e in journal(out)}),
               table_identical_to_local=table(out) == table(os.path.join(work, 'w1')),
               table_identical_to_local_2=table(out) == table(os.path.join(work, 'w2')),
               code_states=commits(out, os.path.join(work, 'w1')),
               code_states_with_local_2=commits(out, os.path.join(work, 'w2')))
    return res


def resume(work, after_rows: int = 3):
    out = os.path.join(work, 'resume')
    cmd = [*KITE, 'sweep', *ISSUE_GRID, '--workers', '2', '--out', out, '--no-progress']
    shutil.rmtree(out, ignore_errors=True)       # the interrupt must hit a sweep that starts from nothing
    with open(out + '.log', 'w', encoding='utf-8') as log:
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        path = os.path.join(out, 'runs.jsonl')
        while p.poll() is None and not (os.path.exists(path) and len(journal(out)) >= after_rows):
            time.sleep(0.05)
        p.send_signal(signal.SIGINT)
        rc = p.wait(120)
    done = len(journal(out))
    second = timed(cmd + ['--resume'], out + '-resume.log')
    with open(out + '-resume.log', encoding='utf-8') as f:
        last = [line for line in f.read().splitlines() if line.startswith('kite sweep:')][0]
    entries = journal(out)
    return {'interrupted_rc': rc, 'rows_before_resume': done, 'resume': second, 'resume_line': last,
            'journal_entries_after': len(entries), 'distinct_rows': len({e['case_id'] for e in entries}),
            'table_identical_to_uninterrupted': table(out) == table(os.path.join(work, 'ext')),
            'code_states': commits(out, os.path.join(work, 'ext'))}


def curve(work):
    out = os.path.join(work, 'curve')
    started = time.strftime('%Y-%m-%d %H:%M:%S')
    res = timed([*KITE, 'sweep', *CURVE_GRID, '--workers', '2', '--out', out, '--no-progress', '--fresh'],
                out + '.log')
    for src, dst in FIGURES.items():
        shutil.copyfile(os.path.join(out, src), dst)
    from kite_tools.sweep.table import read_csv
    rows = read_csv(os.path.join(out, 'sweep.csv'))
    res['rows'], res['started'] = len(rows), started
    res['by_wind'] = _curve_table(rows)
    return res


def _curve_table(rows):
    out = {}
    for r in rows:
        key = f"{r['controller.mode']}@{r['wind.speed_mps']}"
        d = out.setdefault(key, {'elec_w': [], 'mech_w': [], 'slack_s': [], 'stall_s': [], 'crashed': [],
                                 'cycle_s': []})
        for k, col in (('elec_w', 'mean_elec_power_w'), ('mech_w', 'mean_mech_power_w'), ('slack_s', 'slack_time_s'),
                       ('stall_s', 'stall_time_s'), ('cycle_s', 'cycle_duration_s')):
            d[k].append(float(r[col]) if r.get(col) else None)
        d['crashed'].append(r.get('crashed') == 'True')
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--skip-curve', action='store_true', help='not the 102-run power curve')
    ap.add_argument('--workdir', default=None, help='keep the sweeps here (default: a temporary folder)')
    a = ap.parse_args()
    work = a.workdir or tempfile.mkdtemp(prefix='kite-bench-sweep-')
    os.makedirs(work, exist_ok=True)
    doc = {'what': 'kite sweep on Dask: 2 vs 1 local workers, an external scheduler, interrupt and resume',
           'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'started': time.strftime('%Y-%m-%d %H:%M:%S'),
           'command': 'kite sweep ' + ' '.join(ISSUE_GRID), 'local': local_ratio(work)}
    doc['process_pool_2'] = process_pool(work)
    doc['external_scheduler'] = external(work)
    doc['resume'] = resume(work)
    if not a.skip_curve:
        doc['power_curve'] = curve(work)
    elif os.path.exists(OUT_JSON):       # keep the last measured curve (its figures are in docs/benchmarks/)
        prev = json.loads(Path(OUT_JSON).read_text(encoding='utf-8'))
        doc['power_curve'] = prev.get('power_curve')
        if doc['power_curve']:
            doc['power_curve'].setdefault('started', prev['started'])
    Path(OUT_JSON).write_text(json.dumps(doc, indent=1), encoding='utf-8')
    from sweep_page import write_page
    write_page(doc, PAGE)
    print(summary(doc) + f'\nwrote {OUT_JSON} (sweeps in {work})')
    return 0


def summary(doc) -> str:
    loc = doc['local']
    return (f"workers 1: {loc['workers_1']['wall_s']:.1f} s, workers 2: {loc['workers_2']['wall_s']:.1f} s, ratio "
            f"{loc['ratio_2_to_1']:.2f} (load {loc['workers_2']['load_before'][0]:.1f}, steal "
            f"{loc['workers_2']['cpu_steal_fraction']:.0%}); tables identical {loc['tables_identical']}; process "
            f"pool of 2: {doc['process_pool_2']['wall_s']:.1f} s; external scheduler identical "
            f"{doc['external_scheduler'].get('table_identical_to_local')}; resume: {doc['resume']['resume_line']}")


if __name__ == '__main__':
    raise SystemExit(main())
