"""`kite tune` end to end in DIR: the search (study.log, trials.csv), the selection (selection/), the gain
schedule (schedule.yaml), the validation (validation/, validation.csv, validation.png) and report.md.
Every stage resumes: the studies from their journal, the runs of selection and validation from theirs.
"""
from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from typing import Any, Dict, List, Optional, Sequence

from kite_tools.sweep import engine
from kite_tools.sweep.table import git_commit, write_csv
from kite_tools.tune import markdown, report, space
from kite_tools.tune.select import select, write_schedule
from kite_tools.tune.study import STORAGE, TuneSpec, complete, open_studies, search

SPEC = 'tune.json'


@dataclass(frozen=True)
class Stages:
    select_k: int = 4
    select_seeds: Sequence[int] = (11, 12, 13)
    validate_winds: Sequence[float] = ()              # default: the tuned winds and the midpoints between them
    validate_seeds: Sequence[int] = (101, 102, 103, 104, 105)
    validate_duration_s: Optional[float] = 600.0


class TuneError(RuntimeError):
    pass


def default_validation_winds(winds: Sequence[float]) -> List[float]:
    w = sorted(winds)
    return sorted(set(w) | {(a + b) / 2 for a, b in zip(w, w[1:], strict=False)})


def today(spec: TuneSpec) -> Dict[str, float]:
    """The knobs' values in the scenario as it is (its controller: section on the defaults): the incumbent."""
    from kite_sim.scenario import load_scenario
    from kite_tools.batch import controller_settings
    return space.defaults(spec.knobs, controller_settings(load_scenario(spec.scenario, list(spec.fixed))))


def _spec_doc(spec: TuneSpec) -> Dict[str, Any]:
    doc = asdict(spec)
    doc.pop('trials')                       # the budget may grow on --resume; the rest may not change
    return json.loads(json.dumps(doc))


def prepare(spec: TuneSpec, out_dir: str, resume: bool) -> None:
    path = os.path.join(out_dir, SPEC)
    if os.path.exists(os.path.join(out_dir, STORAGE)):
        if not resume:
            raise TuneError(f'{out_dir} already holds a tune: --resume to continue it')
        with open(path, encoding='utf-8') as f:
            old = json.load(f)
        if old != _spec_doc(spec):
            diff = sorted(k for k in old if old.get(k) != _spec_doc(spec).get(k))
            raise TuneError(f'{out_dir} holds a tune with other settings ({", ".join(diff)}): use another --out')
    os.makedirs(out_dir, exist_ok=True)
    with open(path, 'w', encoding='utf-8') as f:
        json.dump(_spec_doc(spec), f, indent=1)


def trials_table(path: str, studies: Dict[float, Any]) -> None:
    rows = []
    for wind, st in studies.items():
        for t in complete(st):
            row = {'wind_mps': wind, 'trial': t.number, 'mean_elec_power_w': t.value,
                   'feasible': t.user_attrs.get('feasible')}
            row.update({f'constraint.{k}': v for k, v in t.user_attrs.get('constraints', {}).items()})
            row.update(t.params)
            rows.append(row)
    write_csv(path, rows, lead=())


def run_tune(spec: TuneSpec, out_dir: str, stages: Stages = Stages(), workers: Optional[int] = None,
             scheduler: Optional[str] = None, resume: bool = False, progress: bool = True) -> Dict[str, Any]:
    prepare(spec, out_dir, resume)
    incumbent = today(spec)
    winds = list(stages.validate_winds) or default_validation_winds(spec.winds)
    with engine.dask_client(workers, scheduler) as client:
        studies = open_studies(spec, out_dir, incumbent)
        ran = search(client, spec, studies, progress)
        trials_table(os.path.join(out_dir, 'trials.csv'), studies)
        choices = select(client, spec, studies, stages.select_k, stages.select_seeds, stages.validate_duration_s,
                         out_dir, incumbent, progress)
        info = {'select_k': stages.select_k, 'select_seeds': list(stages.select_seeds), 'validate_winds': winds,
                'validate_seeds': list(stages.validate_seeds), 'validate_duration': stages.validate_duration_s}
        about = {'scenario': spec.scenario, 'scenario_sha256': spec.scenario_sha256, 'git_commit': git_commit(),
                 'fixed_overrides': list(spec.fixed), 'training_seeds': list(spec.seeds), **info}
        sched_path = os.path.join(out_dir, 'schedule.yaml')
        write_schedule(sched_path, choices, spec, about)
        from kite_control.control.schedule import load
        rows = report.validate(client, spec, load(sched_path), winds, stages.validate_seeds,
                               stages.validate_duration_s, out_dir, progress)
    stats = {w: {'trials': len(complete(st)), 'feasible': sum(bool(t.user_attrs.get('feasible'))
                                                             for t in complete(st))} for w, st in studies.items()}
    report.figure(os.path.join(out_dir, 'validation.png'), rows, spec.winds)
    verdict = markdown.write(os.path.join(out_dir, 'report.md'), spec, info, choices, stats, rows, incumbent)
    return {'trials_run': ran, 'stats': stats, 'choices': [asdict(c) for c in choices], 'verdict': verdict,
            'schedule': sched_path, 'report': os.path.join(out_dir, 'report.md')}
