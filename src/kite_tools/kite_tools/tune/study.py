"""The search: one Optuna study per wind (TPE with constraints), stored in a journal file so it resumes, its
trials run on the Dask workers.

Trials go in rounds: each study asks `batch` trials, every trial's runs (one per training seed) go to the
cluster together, and the trials are told in the order they were asked once the round is done. The sampler is
re-seeded at each round from the study's seed and its number of complete trials, so a study depends only on its
settings and the run results, not on the engine, the number of workers or the order runs finish in. The first
trial of a new study is today's set-points (the incumbent). Trials an interrupt left RUNNING are failed on
resume and their set-points asked again first.
"""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from kite_tools.sweep import engine
from kite_tools.sweep.cases import Case
from kite_tools.tune import objective, space
from kite_tools.tune.objective import Limits

STORAGE = 'study.log'
CONSTRAINT_KEYS = ('unsafe_s', 'rms_over_a', 'tension_over_n', 'low_tension_over_s')


@dataclass(frozen=True)
class TuneSpec:
    scenario: str
    scenario_sha256: str
    winds: Tuple[float, ...]
    seeds: Tuple[int, ...]                      # training gust seeds (wind.seed)
    fixed: Tuple[str, ...] = ()                 # overrides of every run (--set), e.g. the wind noise
    duration_s: Optional[float] = None
    skip_cycles: int = 1
    trials: int = 200                           # per wind
    batch: int = 8
    seed: int = 0
    knobs: Tuple[space.Knob, ...] = field(default_factory=lambda: tuple(space.knobs()))
    limits: Limits = Limits()
    mode: str = 'adaptive'


def run_case_for(spec: TuneSpec, wind: float, seed: int, values, index: int = 0,
                 duration_s: Optional[float] = None, mode: Optional[str] = None) -> Case:
    """The batch run of these set-points at this wind and gust seed."""
    axes = (('controller.mode', mode or spec.mode), ('wind.speed_mps', f'{wind:g}'), ('wind.seed', str(seed)))
    over = spec.fixed + tuple(f'{k}={v}' for k, v in axes) + tuple(space.overrides(values))
    return Case(index, spec.scenario, spec.scenario_sha256, over, axes,
                spec.duration_s if duration_s is None else duration_s, spec.skip_cycles)


def _sampler(spec: TuneSpec, wind: float, n_complete: int):
    import optuna
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', optuna.exceptions.ExperimentalWarning)
        seed = (spec.seed * 1_000_003 + round(wind * 1000) * 7919 + n_complete) % 2 ** 32
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=max(spec.batch, 10))


def study_name(spec: TuneSpec, wind: float) -> str:
    return f'{spec.scenario}@{wind:g}'


def open_studies(spec: TuneSpec, out_dir: str, incumbent: Dict[str, float]) -> Dict[float, object]:
    """One study per wind in out_dir's journal; a new one gets the incumbent as its first trial."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = JournalStorage(JournalFileBackend(os.path.join(out_dir, STORAGE)))
    studies = {}
    for wind in spec.winds:
        st = optuna.create_study(study_name=study_name(spec, wind), storage=storage, direction='maximize',
                                 load_if_exists=True, sampler=_sampler(spec, wind, 0))
        if not st.trials:
            st.enqueue_trial(incumbent)
        for t in st.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            st.enqueue_trial(t.params)
            st.tell(t.number, state=optuna.trial.TrialState.FAIL)
        studies[wind] = st
    return studies


def complete(study) -> List[object]:
    import optuna
    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def _ask(spec: TuneSpec, studies: Dict[float, object]) -> List[Tuple[float, object, List[Case]]]:
    """This round's trials of every study that still wants some, each with its runs (indexed across the round)."""
    asked, n_cases = [], 0
    for wind, st in studies.items():
        n_done = len(complete(st))
        want = min(spec.batch, spec.trials - n_done)
        if want <= 0:
            continue
        st.sampler = _sampler(spec, wind, n_done)
        for _ in range(want):
            trial = st.ask()
            values = space.suggest(trial, spec.knobs)
            cases = [run_case_for(spec, wind, s, values, n_cases + i) for i, s in enumerate(spec.seeds)]
            n_cases += len(cases)
            asked.append((wind, trial, cases))
    return asked


def brief(row) -> Dict[str, object]:
    keys = ('status', 'error', 'cycles', 'mean_elec_power_w', 'mean_mech_power_w', 'slack_time_s', 'stall_time_s',
            'crash_time_s', 'in_cycles.main_current_rms_a', 'in_cycles.max_tension_n',
            'in_cycles.tension_below_5n_s', 'aero_out_of_range_s')
    return {k: row.get(k) for k in keys}


def run_round(client, spec: TuneSpec, studies: Dict[float, object], bar, failed: List[int]) -> int:
    """Ask, run on the cluster, tell (in the asking order); returns the number of trials told. failed[0] counts
    the runs that raised or were lost."""
    asked = _ask(spec, studies)
    if not asked:
        return 0
    rows: Dict[int, dict] = {}
    for case, res in engine.run_cases(client, [c for _, _, cs in asked for c in cs]):
        rows[case.index] = res.row
        failed[0] += res.row.get('status') != 'ok'
        bar.update(1)
    for wind, trial, cases in asked:
        runs = [rows[c.index] for c in cases]
        power, cons = objective.score(runs, spec.limits)
        for k in CONSTRAINT_KEYS:            # TPE ranks the infeasible trials by these (<= 0: met)
            trial.set_constraint(k, cons[k])
        trial.set_user_attr('constraints', cons)
        trial.set_user_attr('feasible', objective.feasible(cons))
        trial.set_user_attr('runs', [brief(r) for r in runs])
        studies[wind].tell(trial, power)
    return len(asked)


def search(client, spec: TuneSpec, studies: Dict[float, object], progress: bool = True) -> int:
    """Rounds until every study has its trials; returns the number of trials run now."""
    left = sum(max(0, spec.trials - len(complete(st))) for st in studies.values())
    told, failed = 0, [0]
    with engine.progress_bar(left * len(spec.seeds), progress, desc='trial runs') as bar:
        while True:
            n = run_round(client, spec, studies, bar, failed)
            if n == 0:
                return told
            told += n
            best = {w: best_trials(st, 1) for w, st in studies.items()}
            bar.set_postfix_str(f'{failed[0]} failed; ' + ', '.join(
                f'{w:g} m/s best {_fmt(b[0]) if b else "-"}' for w, b in best.items()), refresh=False)


def _fmt(t) -> str:
    return f"{t.value:.1f} W{'' if t.user_attrs.get('feasible') else ' (infeasible)'}"


def best_trials(study, k: int) -> Sequence[object]:
    """The k best complete trials: feasible ones by power, then the others by least violation."""
    done = complete(study)
    ok = sorted((t for t in done if t.user_attrs.get('feasible')), key=lambda t: (-t.value, t.number))
    bad = sorted((t for t in done if not t.user_attrs.get('feasible')),
                 key=lambda t: (objective.violation(t.user_attrs.get('constraints', {})), -t.value, t.number))
    return (ok + bad)[:k]
