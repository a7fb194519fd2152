"""DIR/report.md of a tune: the schedule, the search and selection, the validation, and a verdict per wind."""
from __future__ import annotations

import math
from typing import Any, Dict, List, Mapping, Sequence

from kite_tools.tune.study import TuneSpec


def _v(x: Any, fmt: str = '.1f') -> str:
    if isinstance(x, float) and not math.isfinite(x):
        return 'n/a'
    return format(x, fmt) if isinstance(x, (int, float)) and not isinstance(x, bool) else str(x)


def _show(name: str, v: float) -> str:
    return f'{math.degrees(v):.2f} deg' if name.endswith('_rad') else f'{v:.4g}'


def schedule_table(choices: Sequence[Any], today: Mapping[str, float]) -> List[str]:
    ordered = sorted(choices, key=lambda c: c.wind)
    out = ['| set-point | today | ' + ' | '.join(f'{c.wind:g} m/s' for c in ordered) + ' |',
           '| --- | --- | ' + ' | '.join('---' for _ in ordered) + ' |']
    for name in ordered[0].values:
        out.append(f'| `{name}` | {_show(name, today[name])} | '
                   + ' | '.join(_show(name, c.values[name]) for c in ordered) + ' |')
    return out


def search_table(choices: Sequence[Any], stats: Mapping[float, Mapping[str, Any]]) -> List[str]:
    out = ['| wind m/s | trials | feasible trials | chosen trial | its W on the training seeds | on the selection '
           "seeds | meets every constraint there | today's set-points won |", '| --- ' * 8 + '|']
    for c in sorted(choices, key=lambda c: c.wind):
        s = stats[c.wind]
        out.append(f"| {c.wind:g} | {s['trials']} | {s['feasible']} | {c.trial} | {_v(c.search_w)} | {_v(c.select_w)} "
                   f"| {'yes' if c.feasible else 'no: ' + _violations(c.constraints)} | "
                   f"{'yes' if c.incumbent else 'no'} |")
    return out


def _violations(cons: Mapping[str, float]) -> str:
    return ', '.join(f'{k} +{v:.3g}' for k, v in cons.items() if v > 0) or 'none'


def validation_table(rows: Sequence[Mapping[str, Any]], tuned_winds: Sequence[float]) -> List[str]:
    out = ['| wind m/s | tuned at | controller | mean elec W (min-max) | mech W | runs without crash/stall/slack | '
           'meeting every constraint | slack s (max) | stall s (max) | rms A (max) | tension N (max) | <5 N s (max) '
           '| aero model out s (max) |', '| --- ' * 13 + '|']
    for r in rows:
        seen = 'yes' if any(abs(r['wind_mps'] - w) < 1e-9 for w in tuned_winds) else '**no**'
        out.append(f"| {r['wind_mps']:g} | {seen} | {r['controller']} | {_v(r['mean_elec_power_w'])} "
                   f"({_v(r['min_elec_power_w'])}-{_v(r['max_elec_power_w'])}) | {_v(r['mean_mech_power_w'])} | "
                   f"{r['clean_runs']}/{r['runs']} | {r['feasible_runs']}/{r['runs']} | "
                   f"{_v(r['slack_s_max'], '.2f')} | {_v(r['stall_s_max'], '.2f')} | {_v(r['rms_a_max'])} | "
                   f"{_v(r['tension_max_n'], '.0f')} | "
                   f"{_v(r['below_5n_s_max'], '.2f')} | {_v(r['aero_out_s_max'], '.2f')} |")
    return out


def verdicts(rows: Sequence[Mapping[str, Any]]) -> List[Dict[str, Any]]:
    """Per wind: does the tuned schedule beat ADAPTIVE's mean power with no crash, stall or slack in any run?"""
    by = {(r['controller'], r['wind_mps']): r for r in rows}
    out = []
    for w in sorted({r['wind_mps'] for r in rows}):
        t, a = by[('tuned', w)], by[('adaptive', w)]
        clean = t['clean_runs'] == t['runs']
        out.append({'wind_mps': w, 'tuned_w': t['mean_elec_power_w'], 'adaptive_w': a['mean_elec_power_w'],
                    'ratio': t['mean_elec_power_w'] / a['mean_elec_power_w'] if a['mean_elec_power_w'] else math.nan,
                    'clean': clean, 'all_constraints': t['feasible_runs'] == t['runs'],
                    'beats': clean and t['mean_elec_power_w'] > a['mean_elec_power_w']})
    return out


def write(path: str, spec: TuneSpec, info: Mapping[str, Any], choices, stats, rows, today) -> List[Dict[str, Any]]:
    v = verdicts(rows)
    lim = spec.limits
    lines = [f'# kite tune: {spec.scenario}, {spec.mode.upper()} set-points per wind', '',
             f"Every run: `{' '.join(spec.fixed) or '(scenario as it is)'}`; search at "
             f"{', '.join(f'{w:g}' for w in spec.winds)} m/s, {spec.trials} trials per wind (TPE, seed {spec.seed}, "
             f"rounds of {spec.batch}), training seeds "
             f"{list(spec.seeds)}, {_v(spec.duration_s or 'scenario', 'g')} s runs; selection of the best "
             f"{info['select_k']} on seeds {info['select_seeds']}; validation on seeds {info['validate_seeds']} at "
             f"{info['validate_winds']} m/s, {_v(info['validate_duration'], 'g')} s runs. Constraints: no crash, "
             f'stall or slack; rms main current <= {lim.rms_a:g} A, tension <= {lim.tension_max_n:g} N and at most '
             f'{lim.low_tension_s:g} s below 5 N over the measured cycles. Power: mean electrical over whole cycles '
             f'after {spec.skip_cycles} warm-up cycle(s).', '', '## The schedule (schedule.yaml)', '',
             *schedule_table(choices, today), '', '## Search and selection', '', *search_table(choices, stats), '',
             '## Validation (gust seeds the tuning never saw)', '', *validation_table(rows, spec.winds), '',
             '## Verdict', '']
    for x in v:
        lines.append(f"- {x['wind_mps']:g} m/s: tuned {_v(x['tuned_w'])} W vs ADAPTIVE {_v(x['adaptive_w'])} W "
                     f"(x{_v(x['ratio'], '.3f')}), {'no' if x['clean'] else 'SOME'} crash/stall/slack, "
                     f"{'every' if x['all_constraints'] else 'not every'} constraint met: "
                     f"**{'beats' if x['beats'] else 'does not beat'} ADAPTIVE**")
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines) + '\n')
    return v
