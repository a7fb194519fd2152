"""From the studies to the gain schedule: each wind's best few trials are run again on selection seeds (seeds
neither the search nor the validation uses) at the validation duration, and the best one that still meets every
constraint there becomes that wind's point of the schedule (if none does, the least violating, marked so).
The selection runs are a sweep (DIR/selection/): they resume like one.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence

from kite_control.control import schedule as gain_schedule
from kite_tools.sweep.core import run_sweep
from kite_tools.tune import objective
from kite_tools.tune.study import TuneSpec, best_trials, run_case_for


@dataclass
class Choice:
    wind: float
    trial: int
    values: Dict[str, float]
    search_w: float                   # its mean power on the training seeds
    select_w: float                   # on the selection seeds
    constraints: Dict[str, float]     # worst over the selection runs
    feasible: bool
    incumbent: bool                   # today's set-points won
    candidates: int


def select(client, spec: TuneSpec, studies: Mapping[float, Any], k: int, seeds: Sequence[int],
           duration_s: Optional[float], out_dir: str, incumbent: Mapping[str, float],
           progress: bool = True) -> List[Choice]:
    cands = {w: best_trials(st, k) for w, st in studies.items()}
    cases, owner = [], []
    for w, trials in cands.items():
        for t in trials:
            for s in seeds:
                cases.append(run_case_for(spec, w, s, t.params, len(cases), duration_s))
                owner.append((w, t.number))
    out = run_sweep(cases, os.path.join(out_dir, 'selection'), client=client, resume=True, progress=progress,
                    figures=False)
    by_id = {r['case_id']: r for r in out.rows}
    runs: Dict[tuple, list] = {}
    for c, o in zip(cases, owner, strict=True):
        runs.setdefault(o, []).append(by_id[c.case_id])
    choices = []
    for w, trials in cands.items():
        scored = []
        for t in trials:
            power, cons = objective.score(runs[(w, t.number)], spec.limits)
            scored.append((objective.feasible(cons), -objective.violation(cons), power, t, cons))
        feas, _, power, t, cons = max(scored, key=lambda x: (x[0], x[1] if not x[0] else 0.0, x[2], -x[3].number))
        choices.append(Choice(w, t.number, dict(t.params), t.value, power, cons, feas,
                              all(abs(t.params[n] - v) < 1e-12 for n, v in incumbent.items()), len(trials)))
    return choices


def make_schedule(choices: Sequence[Choice], mode: str) -> gain_schedule.GainSchedule:
    ordered = sorted(choices, key=lambda c: c.wind)
    names = list(ordered[0].values)
    return gain_schedule.GainSchedule(tuple(c.wind for c in ordered),
                                      {n: tuple(c.values[n] for c in ordered) for n in names}, mode)


def write_schedule(path: str, choices: Sequence[Choice], spec: TuneSpec, about: Mapping[str, Any]) -> None:
    sched = make_schedule(choices, spec.mode)
    points = [{'wind_mps': c.wind, 'trial': c.trial, 'search_w': c.search_w, 'select_w': c.select_w,
               'feasible_on_selection_seeds': c.feasible, 'incumbent': c.incumbent} for c in choices]
    header = (f'Gain schedule by kite tune: {spec.mode.upper()} set-points against the wind estimate, '
              f'{spec.scenario}.\n'
              'Load: kite_control.control.schedule.load(path).at(wind_mps) -> {parameter: value}.\n'
              'Between points linear in the wind; outside them the end values.')
    gain_schedule.dump(sched, path, about={**about, 'points': points}, header=header)
