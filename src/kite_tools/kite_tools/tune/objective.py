"""What a trial scores: the mean electrical power over its runs (one per gust seed), and its constraints, each a
number that is <= 0 when met (Optuna's convention), the worst run counting:

- crash, stall, slack: seconds of each over the whole run, summed (a flag without seconds counts as 1 s);
- the main current's rms over the measured cycles within the motor's continuous rating (Table 6.3, 12.5 A);
- the true tension over the measured cycles within thesis Table 7.5: at most 150 N, and at most
  `low_tension_s` seconds below 5 N;
- every run completed at least one measured cycle, without an error.

The measured cycles are those the mean powers are taken over (after the warm-up: the airborne start's transient
belongs to the scenario, not to the set-points); crash, stall and slack count from the first second.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Dict, Mapping, Sequence, Tuple

PENALTY = 1000.0        # a constraint value for a run that has no figure (error, no measured cycle)


@dataclass(frozen=True)
class Limits:
    rms_a: float = 12.5             # motor continuous rating, thesis Table 6.3
    tension_max_n: float = 150.0    # thesis Table 7.5
    low_tension_s: float = 0.0      # seconds below Table 7.5's 5 N allowed over the measured cycles

    @classmethod
    def parse(cls, items: Sequence[str]) -> 'Limits':
        """From 'rms_a=12.5'-style strings (kite tune --limit)."""
        known = asdict(cls())
        vals: Dict[str, float] = {}
        for text in items:
            k, _, v = text.partition('=')
            if k not in known:
                raise ValueError(f'--limit {text!r}: known limits {", ".join(known)}')
            vals[k] = float(v)
        return cls(**vals)


def number(row: Mapping[str, Any], key: str) -> float:
    v = row.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else float('nan')


def run_constraints(row: Mapping[str, Any], lim: Limits) -> Dict[str, float]:
    """One run's constraint values (<= 0: met)."""
    if row.get('status') != 'ok' or not row.get('cycles'):
        return {'unsafe_s': PENALTY, 'rms_over_a': PENALTY, 'tension_over_n': PENALTY, 'low_tension_over_s': PENALTY}
    flags = sum(bool(row.get(k)) for k in ('crashed', 'stalled', 'slack'))
    seconds = sum(number(row, k) for k in ('crash_time_s', 'stall_time_s', 'slack_time_s'))
    values = {'unsafe_s': max(seconds, float(flags)),
              'rms_over_a': number(row, 'in_cycles.main_current_rms_a') - lim.rms_a,
              'tension_over_n': number(row, 'in_cycles.max_tension_n') - lim.tension_max_n,
              'low_tension_over_s': number(row, 'in_cycles.tension_below_5n_s') - lim.low_tension_s}
    return {k: (PENALTY if v != v else v) for k, v in values.items()}


def score(rows: Sequence[Mapping[str, Any]], lim: Limits) -> Tuple[float, Dict[str, float]]:
    """(mean electrical power over the runs, worst constraint values over the runs)."""
    powers = [number(r, 'mean_elec_power_w') if r.get('status') == 'ok' and r.get('cycles') else 0.0 for r in rows]
    per_run = [run_constraints(r, lim) for r in rows]
    worst = {k: max(c[k] for c in per_run) for k in per_run[0]}
    return sum(powers) / len(powers), worst


def feasible(constraints: Mapping[str, float]) -> bool:
    return all(v <= 0.0 for v in constraints.values())


def violation(constraints: Mapping[str, float]) -> float:
    return sum(max(0.0, v) for v in constraints.values())
