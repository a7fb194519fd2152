"""A sweep's figures from its table rows: the power curve (electrical and mechanical mean power against wind,
one line per mode / gear / other axis, seeds averaged with their range as error bars, the thesis's Table 6.4
rows and Chapter 7 optimum marked), slack / stall / crash seconds against wind, and the cycle time.

A point drawn hollow had a crash, stall or slack in at least one of its runs; a run without a whole measured
cycle has no power or cycle time and is left out of those two figures.
"""
from __future__ import annotations

import os
from collections import defaultdict
from typing import Any, Dict, List, Mapping, Sequence, Tuple

# thesis Table 6.4 (AUTO): label, wind m/s, mechanical W, electrical W
TABLE_6_4 = (('6.2 GR 3.43', 22, 111, 70), ('6.4 GR 2', 22, 65, 40), ('6.4c GR 2', 22, 130, 80),
             ('6.5b GR 2', 20, 70, 37), ('6.5e GR 2', 25, 184, 121))
# thesis 7.5: optimal control at one gear ratio, Table 7.5 limits, 5 s and 15 s cycles: 217 and 220 W average
# cable (mechanical) power. The section does not restate its wind; Chapter 5's experiments it compares with
# ran at 22 m/s, where it is drawn.
CHAPTER_7 = (22.0, 217.0, 220.0)
AVERAGED = ('wind.speed_mps', 'wind.seed', 'sensors.seed')   # axes a line is drawn across or averages over
FILES = ('power_curve.png', 'safety.png', 'cycle_time.png')
PER_CYCLE = ('mean_elec_power_w', 'mean_mech_power_w', 'cycle_duration_s')   # undefined without a whole cycle


def _f(v: Any) -> float:
    return float(v) if v not in (None, '') else float('nan')


def _bad(r: Mapping[str, Any]) -> bool:
    return any(str(r.get(k)) == 'True' for k in ('crashed', 'stalled', 'slack'))


def line_label(r: Mapping[str, Any], axis_keys: Sequence[str]) -> str:
    gear = _f(r.get('gear_ratio'))
    parts = [str(r.get('mode')), f'GR {gear:.3g}']
    parts += [f'{k}={r[k]}' for k in axis_keys if k not in AVERAGED and k not in ('controller.mode',
                                                                                 'winch.gear_ratio')]
    return ', '.join(parts)


def series(rows: Sequence[Mapping[str, Any]], key: str, axis_keys: Sequence[str]
           ) -> Dict[str, List[Tuple[float, float, float, float, bool]]]:
    """label -> [(wind, mean, min, max, any run bad)] over the ok rows, by wind."""
    acc: Dict[str, Dict[float, list]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r.get('status') == 'ok' and (key not in PER_CYCLE or int(_f(r.get('cycles')) or 0) > 0):
            acc[line_label(r, axis_keys)][_f(r.get('wind_mps'))].append((_f(r.get(key)), _bad(r)))
    out = {}
    for label, by_wind in acc.items():
        pts = []
        for w in sorted(by_wind):
            ys = [y for y, _ in by_wind[w]]
            pts.append((w, sum(ys) / len(ys), min(ys), max(ys), any(b for _, b in by_wind[w])))
        out[label] = pts
    return out


def _draw(ax, pts, colour, style: str, label: str) -> None:
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    err = [[p[1] - p[2] for p in pts], [p[3] - p[1] for p in pts]]
    ax.errorbar(xs, ys, yerr=err if any(e > 0 for e in err[0] + err[1]) else None, color=colour, linestyle=style,
                capsize=2, label=label)
    for p in pts:
        ax.plot([p[0]], [p[1]], 'o', color=colour, markerfacecolor='none' if p[4] else colour, markersize=5)


def power_curve(ax, rows, axis_keys) -> None:
    elec, mech = series(rows, 'mean_elec_power_w', axis_keys), series(rows, 'mean_mech_power_w', axis_keys)
    for i, label in enumerate(sorted(elec)):
        _draw(ax, elec[label], f'C{i % 10}', '-', f'{label}: electrical')
        _draw(ax, mech[label], f'C{i % 10}', '--', f'{label}: mechanical')
    ax.scatter([w for _, w, _, _ in TABLE_6_4], [e for *_, e in TABLE_6_4], marker='s', color='k', zorder=5,
               label='thesis Table 6.4 (AUTO): electrical')
    ax.scatter([w for _, w, _, _ in TABLE_6_4], [m for _, _, m, _ in TABLE_6_4], marker='^', color='k', zorder=5,
               label='thesis Table 6.4 (AUTO): mechanical')
    w7, lo7, hi7 = CHAPTER_7
    ax.errorbar([w7], [(lo7 + hi7) / 2], yerr=[[(hi7 - lo7) / 2]], marker='*', markersize=14, color='gold',
                markeredgecolor='k', linestyle='none', zorder=6,
                label='thesis Ch. 7 optimum, one gear: 217-220 W mechanical')
    ax.set_xlabel('wind speed, m/s')
    ax.set_ylabel('mean power over whole cycles, W')
    ax.set_title('Power curve (hollow: crash, stall or slack in a run)')


def _figure(path: str, draw, rows, axis_keys, nrows: int = 1, size=(9, 5.5)) -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(nrows, 1, figsize=size, sharex=True, squeeze=False)
    draw([a[0] for a in axes], rows, axis_keys)
    for a in axes:
        a[0].grid(True, alpha=0.3)
        if a[0].get_legend_handles_labels()[0]:
            a[0].legend(fontsize=6, loc='best')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _safety(axes, rows, axis_keys) -> None:
    for ax, key, what in zip(axes, ('slack_time_s', 'stall_time_s', 'crash_time_s'), ('slack', 'stall', 'crashed'),
                             strict=True):
        for i, (label, pts) in enumerate(sorted(series(rows, key, axis_keys).items())):
            _draw(ax, pts, f'C{i % 10}', '-', label)
        ax.set_ylabel(f'{what}, s')
    axes[0].set_title('Seconds of slack, stall and crash per run (mean over seeds, range as bars)')
    axes[-1].set_xlabel('wind speed, m/s')


def _cycle_time(axes, rows, axis_keys) -> None:
    for i, (label, pts) in enumerate(sorted(series(rows, 'cycle_duration_s', axis_keys).items())):
        _draw(axes[0], pts, f'C{i % 10}', '-', label)
    axes[0].set_xlabel('wind speed, m/s')
    axes[0].set_ylabel('mean cycle time, s')
    axes[0].set_title('Cycle time (reel-out + reel-in) against wind')


def draw_all(out_dir: str, rows: Sequence[Mapping[str, Any]], axis_keys: Sequence[str]) -> List[str]:
    """The three PNGs in out_dir; none when no row is ok."""
    if not any(r.get('status') == 'ok' for r in rows):
        return []
    paths = [os.path.join(out_dir, f) for f in FILES]
    _figure(paths[0], lambda axes, r, k: power_curve(axes[0], r, k), rows, axis_keys)
    _figure(paths[1], _safety, rows, axis_keys, nrows=3, size=(9, 8))
    _figure(paths[2], _cycle_time, rows, axis_keys)
    return paths
