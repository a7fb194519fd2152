"""The report a researcher reads after a field day: PNG plots like thesis Figures 10.24-10.32
(applied voltages, currents, powers, cable position and speed, tension, battery voltage, glider
altitude and pitch) with the controller's mode as shaded bands, and a summary (per-cycle energy,
mean power, efficiency, faults) as Markdown and JSON. Plain Python: matplotlib's Agg backend.
"""
from __future__ import annotations

import json
import math
import os
from typing import Dict, List, Optional, Tuple

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from kite_control.bag.mcap_reader import BagReader  # noqa: E402
from kite_control.estimation.energy import MECH_POWER_BOUND_W  # noqa: E402
from kite_model.contract import FAULT_NAMES, MODE_NAMES, PHASE_REEL_IN, PHASE_REEL_OUT  # noqa: E402
from kite_tools.analysis.decode import Decoder, columns, decoded  # noqa: E402

PHASE_NAMES = {PHASE_REEL_OUT: 'REEL_OUT', PHASE_REEL_IN: 'REEL_IN'}
MODE_COLOURS = {'STOP': '#dddddd', 'LAUNCH': '#ffd27f', 'DEPLOY': '#a6dba0', 'RETRIEVE': '#9ecae1',
                'REEL_OUT': '#a6dba0', 'REEL_IN': '#9ecae1', 'AUTO': '#c2a5cf', 'ADAPTIVE': '#c2a5cf',
                'FAULT': '#f4a582'}
DRIVER_FAULTS = FAULT_NAMES
STATE_FIELDS = ['main_applied_voltage_v', 'storage_applied_voltage_v', 'main_current_a', 'storage_current_a',
                'mech_power_w', 'elec_power_generated_w', 'cable_length_m', 'cable_speed_mps', 'tension_n',
                'battery_voltage_v', 'mech_energy_j', 'elec_energy_generated_j', 'valid']
# (file, title, [(field, label)], y label) -- thesis Figures 10.24-10.32
PLOTS = [
    ('voltages.png', 'Applied voltages', [('main_applied_voltage_v', 'main drive'),
                                         ('storage_applied_voltage_v', 'storage drive')], 'V'),
    ('currents.png', 'Drive currents', [('main_current_a', 'main drive'), ('storage_current_a', 'storage drive')],
     'A'),
    ('powers.png', 'Power', [('mech_power_w', 'mechanical T*v'), ('elec_power_generated_w', 'electrical generated')],
     'W'),
    ('cable_position.png', 'Cable position', [('cable_length_m', 'cable length')], 'm'),
    ('cable_speed.png', 'Cable speed (+ pay-out)', [('cable_speed_mps', 'cable speed')], 'm/s'),
    ('tension.png', 'Tension (estimate)', [('tension_n', 'tension')], 'N'),
    ('battery.png', 'Battery voltage', [('battery_voltage_v', 'battery')], 'V'),
]


def mode_bands(t_s: np.ndarray, labels: List[str]) -> List[Tuple[float, float, str]]:
    """Consecutive runs of the same label -> (start, end, label)."""
    bands: List[Tuple[float, float, str]] = []
    for t, lab in zip(t_s, labels, strict=True):
        if bands and bands[-1][2] == lab:
            bands[-1] = (bands[-1][0], float(t), lab)
        else:
            if bands:
                bands[-1] = (bands[-1][0], float(t), bands[-1][2])
            bands.append((float(t), float(t), lab))
    return bands


def _shade(ax, bands) -> None:
    seen = set()
    for t0, t1, lab in bands:
        ax.axvspan(t0, t1, color=MODE_COLOURS.get(lab, '#eeeeee'), alpha=0.5, lw=0,
                   label=None if lab in seen else lab)
        seen.add(lab)


def _figure(path: str, title: str, t: np.ndarray, series, ylabel: str, bands) -> None:
    fig, ax = plt.subplots(figsize=(10, 3.6))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.14, top=0.9)  # no tight_layout: one draw, not two
    _shade(ax, bands)
    for values, label in series:
        ax.plot(t, values, lw=1.0, label=label)
    ax.set_title(title)
    ax.set_xlabel('time s')
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc='upper right', fontsize=7, ncol=4)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _cycles_from_status(statuses) -> List[dict]:
    cycles: Dict[int, dict] = {}
    for _t, msg in statuses:
        for c in list(msg.cycles) + [msg.last_cycle]:
            if c.index > 0:
                cycles[int(c.index)] = {k: (int(getattr(c, k)) if k == 'index' else float(getattr(c, k)))
                                        for k in ('index', 'start_time_s', 'duration_s', 'mech_energy_j',
                                                  'elec_energy_generated_j', 'mean_mech_power_w',
                                                  'mean_elec_power_w', 'efficiency', 'cable_min_m', 'cable_max_m')}
    return [cycles[k] for k in sorted(cycles)]


def _faults(bag: BagReader, dec: Decoder, t0: int, topics: Dict[str, int]) -> List[dict]:
    faults: List[dict] = []
    if topics.get('/winch/sensors'):
        last = 0
        for t, msg in decoded(bag, '/winch/sensors', dec):
            flags = int(msg.fault_flags)
            if flags != last:
                names = [n for bit, n in DRIVER_FAULTS.items() if flags & bit]
                faults.append({'t_s': (t - t0) * 1e-9, 'source': 'winch_driver',
                               'what': ', '.join(names) if names else 'cleared'})
                last = flags
    if topics.get('/diagnostics'):
        seen = set()
        for t, msg in decoded(bag, '/diagnostics', dec):
            for st in msg.status:
                key = (st.name, st.message)
                if int(st.level) >= 2 and key not in seen:  # ERROR and STALE, once each
                    seen.add(key)
                    faults.append({'t_s': (t - t0) * 1e-9, 'source': st.name, 'what': st.message})
    return sorted(faults, key=lambda f: f['t_s'])


def build_report(bag: BagReader, out_dir: str) -> dict:
    os.makedirs(out_dir, exist_ok=True)
    dec = Decoder(bag)
    topics = {t.name: t.message_count for t in bag.topics()}
    starts = [m.log_time_ns for m in _first_messages(bag)]
    if not starts:
        raise ValueError(f'{bag.path}: the bag holds no messages')
    t0 = min(starts)
    summary: dict = {'bag': bag.path, 'truncated': bag.truncated, 'problems': bag.problems,
                     'topics': topics, 'figures': [], 'missing': []}
    statuses = list(decoded(bag, '/controller/status', dec)) if topics.get('/controller/status') else []
    bands = []
    if statuses:
        ts = np.array([(t - t0) * 1e-9 for t, _ in statuses])
        labels = [PHASE_NAMES.get(int(m.phase)) if int(m.mode) in (4, 5) and int(m.phase) in PHASE_NAMES
                  else MODE_NAMES.get(int(m.mode), str(m.mode)) for _, m in statuses]
        bands = mode_bands(ts, labels)
        summary['modes'] = [{'start_s': a, 'end_s': b, 'mode': lab} for a, b, lab in bands]
    else:
        summary['missing'].append('/controller/status (no mode bands, no cycles)')
    if topics.get('/winch/state'):
        st = columns(bag, '/winch/state', STATE_FIELDS, dec)
        t = (st['t_ns'] - t0) * 1e-9
        for name, title, fields, ylabel in PLOTS:
            _figure(os.path.join(out_dir, name), title, t, [(st[f], lab) for f, lab in fields], ylabel, bands)
            summary['figures'].append(name)
        summary['totals'] = _totals(t, st)
    else:
        summary['missing'].append('/winch/state (no winch plots, no totals)')
    if topics.get('/glider/state'):
        g = columns(bag, '/glider/state', ['relative_altitude_m', 'pitch_rad', 'pitch_setpoint_rad'], dec)
        t = (g['t_ns'] - t0) * 1e-9
        _figure(os.path.join(out_dir, 'glider_altitude.png'), 'Glider altitude above the winch', t,
                [(g['relative_altitude_m'], 'altitude')], 'm', bands)
        _figure(os.path.join(out_dir, 'glider_pitch.png'), 'Glider pitch', t,
                [(np.degrees(g['pitch_rad']), 'pitch'), (np.degrees(g['pitch_setpoint_rad']), 'set-point')],
                'deg', bands)
        summary['figures'] += ['glider_altitude.png', 'glider_pitch.png']
    else:
        summary['missing'].append('/glider/state (no altitude and pitch plots)')
    summary['cycles'] = _cycles_from_status(statuses)
    summary['faults'] = _faults(bag, dec, t0, topics)
    # each read starts the files' problem lists afresh: take them after the last full read, not before the first
    summary['truncated'], summary['problems'] = bag.truncated, bag.problems
    with open(os.path.join(out_dir, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2, default=float)
    with open(os.path.join(out_dir, 'summary.md'), 'w', encoding='utf-8') as f:
        f.write(markdown(summary))
    return summary


def _first_messages(bag: BagReader):
    for f in bag.files:
        for m in f.messages():
            yield m
            break


def counted_states(st: Dict[str, np.ndarray]) -> np.ndarray:
    """The states the totals count: valid, with a mechanical power the winch can have (a bag of an older
    estimator may hold a `valid` start-up transient of ~1 MW: issue 22)."""
    return (st['valid'] > 0.5) & (np.abs(st['mech_power_w']) <= MECH_POWER_BOUND_W)


def _totals(t: np.ndarray, st: Dict[str, np.ndarray]) -> dict:
    """Totals over the counted states only: energies grow only between two of them."""
    span = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    ok = counted_states(st)
    pairs = ok[1:] & ok[:-1]
    counted_s = float(np.sum(np.diff(t)[pairs]))
    mech = float(np.sum(np.diff(st['mech_energy_j'])[pairs]))
    elec = float(np.sum(np.diff(st['elec_energy_generated_j'])[pairs]))
    return {'duration_s': span, 'counted_s': counted_s, 'states': int(len(ok)), 'states_not_counted': int(np.sum(~ok)),
            'mech_energy_j': mech, 'elec_energy_generated_j': elec,
            'mean_mech_power_w': mech / counted_s if counted_s > 0 else 0.0,
            'mean_elec_power_w': elec / counted_s if counted_s > 0 else 0.0,
            'efficiency': elec / mech if mech > 0 else 0.0,
            'min_battery_v': float(np.min(st['battery_voltage_v'][ok])) if ok.any() else None,
            'max_tension_n': float(np.max(st['tension_n'][ok])) if ok.any() else None,
            'cable_range_m': [float(np.min(st['cable_length_m'])), float(np.max(st['cable_length_m']))]}


def _f(x: Optional[float], digits: int = 1) -> str:
    return '-' if x is None or (isinstance(x, float) and math.isnan(x)) else f'{x:.{digits}f}'


def markdown(s: dict) -> str:
    out = [f'# Report of {s["bag"]}', '']
    if s['truncated']:
        out += ['**The bag is truncated** (recorder killed?): the report covers what was readable.', '']
    for p in s['problems']:
        out.append(f'- {p}')
    tot = s.get('totals')
    if tot:
        out += ['## Totals (from /winch/state)', '', '| duration s | mech energy J | elec energy J | mean mech W |'
                ' mean elec W | efficiency | min battery V | max tension N |', '| ---: ' * 8 + '|',
                f'| {_f(tot["duration_s"])} | {_f(tot["mech_energy_j"])} | {_f(tot["elec_energy_generated_j"])} | '
                f'{_f(tot["mean_mech_power_w"])} | {_f(tot["mean_elec_power_w"])} | {_f(100 * tot["efficiency"])} % '
                f'| {_f(tot["min_battery_v"])} | {_f(tot["max_tension_n"])} |', '',
                f'Only valid states with |mech power| <= {MECH_POWER_BOUND_W:g} W count: {tot["states_not_counted"]} '
                f'of {tot["states"]} did not ({_f(tot["counted_s"])} s counted).', '']
    out += ['## Cycles (the controller\'s accounting)', '']
    if s['cycles']:
        out += ['| cycle | start s | duration s | mech J | elec J | mean mech W | mean elec W | efficiency |'
                ' cable m |', '| ---: ' * 9 + '|']
        for c in s['cycles']:
            out.append(f'| {c["index"]} | {_f(c["start_time_s"])} | {_f(c["duration_s"])} | '
                       f'{_f(c["mech_energy_j"])} | {_f(c["elec_energy_generated_j"])} | '
                       f'{_f(c["mean_mech_power_w"])} | {_f(c["mean_elec_power_w"])} | '
                       f'{_f(100 * c["efficiency"])} % | {_f(c["cable_min_m"])}-{_f(c["cable_max_m"])} |')
    else:
        out.append('No completed pumping cycle in the bag.')
    out += ['', '## Faults', '']
    out += [f'- {f["t_s"]:.2f} s, {f["source"]}: {f["what"]}' for f in s['faults']] or ['None recorded.']
    out += ['', '## Figures', ''] + [f'![{n}]({n})' for n in s['figures']]
    if s['missing']:
        out += ['', '## Not in the bag', ''] + [f'- {m}' for m in s['missing']]
    out += ['', '## Topics', '', '| topic | messages |', '| --- | ---: |']
    out += [f'| {k} | {v} |' for k, v in sorted(s['topics'].items())]
    return '\n'.join(out) + '\n'
