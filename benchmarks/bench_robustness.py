"""The robustness matrix: AUTO and ADAPTIVE, each with the lag and the Kalman estimator, over steady winds,
the thesis's 6.9 noise, 1 - cos gusts, wind ramps, two gears and two airframes (`kite sim`, deterministic).

Every cell: mean electrical power, cycles, slack s, stall s, crash, time outside the aero model, peak and
rms main current, min/max tension and the time outside Table 7.5's 5-150 N (all from the plant's truth while
cycling and airborne, at the 50 Hz control period). Writes docs/benchmarks/robustness.json, the table in
docs/perf/robustness.md (between its markers) and the heat map docs/img/robustness.png.
Run from the repo root with env.sh sourced:
    python benchmarks/bench_robustness.py [--jobs N] [--only TEXT]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import time

from kite_tools.batch import run
from kite_winch_driver.safety_settings import SafetySettings

NOISE = 'wind.noise_psd=[0.05, 0.05, 0.005]'          # thesis 6.9, the combined disturbance
MODES = ('auto', 'adaptive')
ESTIMATORS = ('lag', 'kalman')
DURATION_S = 600.0
RAMP_S = 1200.0
TABLE = 'docs/perf/robustness.md'
FIGURE = 'docs/img/robustness.png'
KEYS = ('mean_elec_power_w', 'cycles', 'slack_time_s', 'stall_time_s', 'crashed', 'aero_out_of_range_s',
        'peak_main_current_a', 'main_current_rms_a', 'min_tension_n', 'max_tension_n', 'tension_below_5n_s',
        'tension_above_150n_s', 'final_mode', 'last_transition_reason')


GUSTS = ('wind.gusts=[{start_s: 120, duration_s: 8, speed_mps: 6}, {start_s: 300, duration_s: 8, speed_mps: -6}, '
         '{start_s: 480, duration_s: 4, speed_mps: 6}]')     # 1 - cos, +-6 m/s


def cases() -> list:
    """(label, scenario, overrides, duration) for every wind and winch case."""
    out = []
    for w in (16, 18, 20, 22, 25, 28, 30):
        out.append((f'gear 2, {w} m/s', 'thesis-6.4c', [f'wind.speed_mps={w}'], DURATION_S))
        out.append((f'chain gear, {w} m/s', 'thesis-6.2', [f'wind.speed_mps={w}'], DURATION_S))
    for w in (18, 22, 26):
        for seed in (1, 2, 3):
            out.append((f'gear 2, {w} m/s, 6.9 noise seed {seed}', 'thesis-6.4c',
                        [f'wind.speed_mps={w}', NOISE, f'wind.seed={seed}'], DURATION_S))
        out.append((f'gear 2, {w} m/s, gusts +-6 m/s', 'thesis-6.4c', [f'wind.speed_mps={w}', GUSTS], DURATION_S))
    ramp = ['wind.ramp_start_s=0', f'wind.ramp_duration_s={RAMP_S:g}']
    out.append(('gear 2, ramp 17 -> 29 m/s over 20 min', 'thesis-6.4c',
                ['wind.speed_mps=17', 'wind.ramp_to_mps=29'] + ramp, RAMP_S))
    out.append(('gear 2, drop 26 -> 16 m/s over 20 min', 'thesis-6.4c',
                ['wind.speed_mps=26', 'wind.ramp_to_mps=16'] + ramp, RAMP_S))
    for w in (22, 25):
        out.append((f'gear 2, Spirit 100, {w} m/s', 'thesis-6.4c', [f'wind.speed_mps={w}', 'glider.preset=spirit100'],
                    DURATION_S))
    return out


def jobs(only: str = '') -> list:
    return [(label, sc, ov + [f'controller.mode={m}', f'estimator={e}'], d, m, e)
            for label, sc, ov, d in cases() if only in label for m in MODES for e in ESTIMATORS]


def one(job) -> dict:
    label, scenario, overrides, duration, mode, est = job
    t0 = time.perf_counter()
    try:
        s = run(scenario, duration, overrides).summary
        row = {k: s.get(k) for k in KEYS}
    except Exception as exc:  # noqa: BLE001 - a failing run is a row with its error, not a lost matrix
        row = {'error': f'{type(exc).__name__}: {exc}'}
    per_600 = 600.0 / duration
    row.update(case=label, scenario=scenario, overrides=overrides, duration_s=duration, mode=mode, estimator=est,
               wall_s=time.perf_counter() - t0,
               slack_per_600s=(row.get('slack_time_s') or 0.0) * per_600)
    row['safe'] = safe(row)
    return row


def safe(r: dict) -> bool:
    """Issue 18's point 2: no crash, no stall, slack <= 0.5 s per 600 s, tension inside 5-150 N."""
    if 'error' in r:
        return False
    return (not r['crashed'] and r['stall_time_s'] == 0.0 and r['slack_per_600s'] <= 0.5
            and r['tension_below_5n_s'] == 0.0 and r['tension_above_150n_s'] == 0.0)


def table(rows: list) -> str:
    head = ('| case | mode | est. | elec W | cycles | slack s | stall s | crash | aero out s | peak / rms A | '
            'tension min-max N | outside 5-150 N s | safe |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | '
            '--- | --- | --- | --- |\n')
    body = []
    for r in rows:
        if 'error' in r:
            body.append(f"| {r['case']} | {r['mode']} | {r['estimator']} | error: {r['error']} |||||||||| no |")
            continue
        body.append(
            f"| {r['case']} | {r['mode']} | {r['estimator']} | {r['mean_elec_power_w']:.0f} | {r['cycles']} | "
            f"{r['slack_time_s']:.1f} | {r['stall_time_s']:.1f} | {'yes' if r['crashed'] else 'no'} | "
            f"{r['aero_out_of_range_s']:.1f} | {r['peak_main_current_a']:.0f} / {r['main_current_rms_a'] or 0:.1f} | "
            f"{r['min_tension_n'] or 0:.0f}-{r['max_tension_n'] or 0:.0f} | "
            f"{r['tension_below_5n_s']:.1f} / {r['tension_above_150n_s']:.1f} | {'**yes**' if r['safe'] else 'no'} |")
    return head + '\n'.join(body) + '\n'


def write_table(rows: list, doc: dict) -> None:
    text = open(TABLE, encoding='utf-8').read() if os.path.exists(TABLE) else '# Robustness matrix\n'
    block = (f"<!-- matrix: written by benchmarks/bench_robustness.py -->\n{_summary_line(rows, doc)}\n\n"
             f"{table(rows)}<!-- end of matrix -->")
    if '<!-- matrix:' in text:
        text = re.sub(r'<!-- matrix:.*?<!-- end of matrix -->', lambda _m: block, text, flags=re.S)
    else:
        text += '\n' + block + '\n'
    with open(TABLE, 'w', encoding='utf-8') as f:
        f.write(text)


def _summary_line(rows: list, doc: dict) -> str:
    n_safe = sum(r['safe'] for r in rows)
    by = {m: sum(r['safe'] for r in rows if r['mode'] == m) for m in MODES}
    return (f"{len(rows)} runs, {n_safe} safe (AUTO {by['auto']}, ADAPTIVE {by['adaptive']} of "
            f"{len(rows) // 2} each); wall {doc['wall_s']:.0f} s with {doc['jobs']} jobs, load "
            f"{doc['load_average_before'][0]:.1f} before, {doc['load_average_after'][0]:.1f} after\n\n"
            + _issue_line(rows) + '\n\n' + _limits_line(rows))


def steady_wind_mps(case: str):
    """The steady (or noisy, gusty) wind a case names; None for a ramp or a drop."""
    m = re.search(r'(?:^|, )(\d+(?:\.\d+)?) m/s(?:,|$)', case)
    return float(m.group(1)) if m else None


def _issue_line(rows: list) -> str:
    """Issue 18's counts: ADAPTIVE's crashes, positive power from 18 m/s, >= 1.5x AUTO where AUTO generates,
    slack <= 0.5 s per 600 s; AUTO's crashes."""
    ok = [r for r in rows if 'error' not in r]
    ad = [r for r in ok if r['mode'] == 'adaptive']
    winds = {r['case']: steady_wind_mps(r['case']) for r in ad}
    from18 = [r for r in ad if winds[r['case']] is None or winds[r['case']] >= 18.0]
    auto = {(r['case'], r['estimator']): r for r in ok if r['mode'] == 'auto'}
    paired = [(r, auto[(r['case'], r['estimator'])]) for r in ad if (r['case'], r['estimator']) in auto]
    gen = [(r, a) for r, a in paired if a['mean_elec_power_w'] > 0.0]
    return (f"ADAPTIVE: {sum(r['crashed'] for r in ad)} of {len(ad)} crash, positive power in "
            f"{sum(r['mean_elec_power_w'] > 0.0 for r in from18)} of {len(from18)} cells from 18 m/s, "
            f">= 1.5x AUTO in {sum(r['mean_elec_power_w'] >= 1.5 * a['mean_elec_power_w'] for r, a in gen)} of "
            f"{len(gen)} where AUTO generates, slack <= 0.5 s per 600 s in "
            f"{sum(r['slack_per_600s'] <= 0.5 for r in ad)} of {len(ad)}; AUTO: "
            f"{sum(a['crashed'] for a in auto.values())} of {len(auto)} crash, slack <= 0.5 s per 600 s in "
            f"{sum(a['slack_per_600s'] <= 0.5 for a in auto.values())}")


DRIVER_TRIP_A = SafetySettings().main_peak_current_a     # the driver's overcurrent trip; the batch runner has none


def _limits_line(rows: list) -> str:
    """Table 7.5's band and the driver's trip: ADAPTIVE's totals, its cells short of safe only by < 1 s outside the
    band, and how many of the cells under 1.5x AUTO have an AUTO run that itself passes the trip or 150 N."""
    ok = [r for r in rows if 'error' not in r]
    ad = [r for r in ok if r['mode'] == 'adaptive']
    auto = {(r['case'], r['estimator']): r for r in ok if r['mode'] == 'auto'}
    noise = [r for r in ad if '6.9 noise' in r['case']]
    near = [r for r in ad if not r['safe'] and not r['crashed'] and r['stall_time_s'] == 0.0
            and r['slack_per_600s'] <= 0.5 and r['tension_below_5n_s'] + r['tension_above_150n_s'] < 1.0]
    short = [a for r in ad if (a := auto.get((r['case'], r['estimator']))) and a['mean_elec_power_w'] > 0.0
             and r['mean_elec_power_w'] < 1.5 * a['mean_elec_power_w']]
    unsafe_auto = [a for a in short if a['peak_main_current_a'] > DRIVER_TRIP_A or a['tension_above_150n_s'] > 0.5]
    return (f"Table 7.5 and the driver's {DRIVER_TRIP_A:g} A trip: ADAPTIVE above 150 N "
            f"{sum(r['tension_above_150n_s'] for r in ad):.1f} s in all (6.9 noise cells "
            f"{sum(r['tension_above_150n_s'] for r in noise):.1f} s), below 5 N "
            f"{sum(r['tension_below_5n_s'] for r in ad):.1f} s, peak current "
            f"{max(r['peak_main_current_a'] for r in ad):.0f} A, "
            f"{sum(r['peak_main_current_a'] > DRIVER_TRIP_A for r in ad)} of {len(ad)} cells past the trip; "
            f"{len(near)} more ADAPTIVE cells short of safe only by < 1 s outside 5-150 N; of the {len(short)} cells "
            f"under 1.5x AUTO, {len(unsafe_auto)} have an AUTO run past the trip or > 0.5 s above 150 N")


def figure(rows: list) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    labels = list(dict.fromkeys(r['case'] for r in rows))
    cols = [(m, e) for m in MODES for e in ESTIMATORS]
    fig, axes = plt.subplots(1, 2, figsize=(12, max(4, 0.28 * len(labels))), sharey=True)
    for ax, what in zip(axes, ('power', 'trouble'), strict=True):
        grid = [[_cell(rows, c, m, e, what) for m, e in cols] for c in labels]
        im = ax.imshow(grid, aspect='auto', cmap='viridis' if what == 'power' else 'Reds',
                       vmin=0, vmax=None if what == 'power' else 30)
        ax.set_xticks(range(len(cols)), [f'{m}\n{e}' for m, e in cols], fontsize=7)
        ax.set_title('mean electrical power, W' if what == 'power' else 'slack + stall + outside 5-150 N, s')
        fig.colorbar(im, ax=ax)
    axes[0].set_yticks(range(len(labels)), labels, fontsize=6)
    fig.tight_layout()
    os.makedirs(os.path.dirname(FIGURE), exist_ok=True)
    fig.savefig(FIGURE, dpi=100)
    plt.close(fig)


def _cell(rows, case, mode, est, what) -> float:
    r = next((r for r in rows if r['case'] == case and r['mode'] == mode and r['estimator'] == est), None)
    if r is None or 'error' in r:
        return float('nan')
    if what == 'power':
        return max(0.0, r['mean_elec_power_w'])
    return r['slack_time_s'] + r['stall_time_s'] + r['tension_below_5n_s'] + r['tension_above_150n_s']


def run_all(todo: list, workers: int, scheduler: str) -> list:
    """Every run on Dask: a local cluster of worker processes, or the scheduler given."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            return client.gather(client.map(one, todo, pure=False))
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        return client.gather(client.map(one, todo, pure=False))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 2)
    ap.add_argument('--only', default='', help='only the cases whose label contains this')
    ap.add_argument('--out', default='docs/benchmarks/robustness.json')
    ap.add_argument('--scheduler', default='', help='a Dask scheduler address (default: a local cluster)')
    ap.add_argument('--from-json', default='', help='rewrite the table and the figure from this JSON, no runs')
    a = ap.parse_args()
    if a.from_json:
        doc = json.load(open(a.from_json, encoding='utf-8'))
        write_table(doc['rows'], doc)
        figure(doc['rows'])
        print(_summary_line(doc['rows'], doc))
        return 0
    t0, load_before = time.perf_counter(), os.getloadavg()
    rows = run_all(jobs(a.only), a.jobs, a.scheduler)
    doc = {'what': 'robustness matrix (kite sim): AUTO and ADAPTIVE x lag and Kalman over winds, gusts, ramps, '
                   'gears and airframes', 'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'jobs': a.jobs,
           'load_average_before': load_before, 'load_average_after': os.getloadavg(),
           'wall_s': time.perf_counter() - t0, 'rows': rows}
    with open(a.out, 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=1, default=str)
    if not a.only:
        write_table(rows, doc)
        figure(rows)
    print(_summary_line(rows, doc))
    for r in rows:
        if not r['safe']:
            print(f"unsafe: {r['case']} {r['mode']} {r['estimator']}: "
                  + (r.get('error') or f"slack {r['slack_time_s']:.1f} s, stall {r['stall_time_s']:.1f} s, "
                     f"crash {r['crashed']}, T {r['min_tension_n'] or 0:.0f}-{r['max_tension_n'] or 0:.0f} N "
                     f"({r['tension_below_5n_s']:.1f}/{r['tension_above_150n_s']:.1f} s out), "
                     f"{r['mean_elec_power_w']:.0f} W"))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
