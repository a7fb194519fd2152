"""`kite tune` in miniature (one wind, three trials, 45 s runs on a 25 m relay): the study, schedule and report
are the same whichever number of workers computed them; --resume runs nothing new, a larger budget only the new
trials, and a trial an interrupt left RUNNING is asked again with its set-points. The real tune (thesis-6.4c at
22 and 25 m/s, hundreds of trials) is benchmarks/bench_tune.py."""
from dataclasses import replace

import pytest

from kite_control.control.schedule import load
from kite_sim.scenario import load_scenario
from kite_tools.batch import controller_settings
from kite_tools.sweep.cases import scenario_sha256
from kite_tools.sweep.table import read_csv
from kite_tools.tune import space
from kite_tools.tune.core import Stages, TuneError, run_tune
from kite_tools.tune.study import TuneSpec, open_studies

pytestmark = pytest.mark.integration

FIXED = ('wind.noise_psd=[0.05,0.05,0.005]', 'controller.cycle.cable_max_m=105')
KNOBS = tuple(space.knobs(['adaptive.tension_per_speed2', 'adaptive.retrieve_tension_n', 'adaptive.cable_max_m']))
SPEC = TuneSpec('thesis-6.4c', scenario_sha256('thesis-6.4c'), (22.0,), (1,), FIXED, 45.0, 0, trials=3, batch=2,
                knobs=tuple(replace(k, hi=120.0, lo=100.0) if k.name == 'adaptive.cable_max_m' else k for k in KNOBS))
STAGES = Stages(select_k=2, select_seeds=(11,), validate_winds=(22.0,), validate_seeds=(101,),
                validate_duration_s=45.0)


@pytest.fixture(scope='module')
def two_tunes(tmp_path_factory):
    a, b = tmp_path_factory.mktemp('tune1'), tmp_path_factory.mktemp('tune2')
    out_a = run_tune(SPEC, str(a), STAGES, workers=1, progress=False)
    out_b = run_tune(SPEC, str(b), STAGES, workers=2, progress=False)
    return (a, out_a), (b, out_b)


def test_the_same_study_schedule_and_report_from_one_or_two_workers(two_tunes):
    (a, out_a), (b, out_b) = two_tunes
    assert out_a['trials_run'] == 3 and out_a['stats'] == {22.0: out_a['stats'][22.0]}
    for name in ('trials.csv', 'validation.csv', 'report.md'):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    for name in ('selection/sweep.csv', 'validation/sweep.csv'):   # but their provenance column (others edit the tree)
        assert _rows(a / name) == _rows(b / name), name
    sched = load(str(a / 'schedule.yaml'))
    assert sched == load(str(b / 'schedule.yaml'))
    assert sched.winds_mps == (22.0,) and set(sched.names) == {k.name for k in KNOBS}
    assert 100.0 <= sched.at(22.0)['adaptive.cable_max_m'] <= 120.0
    report = (a / 'report.md').read_text()
    assert 'Verdict' in report and '| 22 | yes | adaptive |' in report
    assert [v['wind_mps'] for v in out_a['verdict']] == [22.0]


def _rows(path):
    rows = read_csv(str(path))
    assert all(r.pop('git_commit') for r in rows)
    return rows


def test_the_first_trial_is_todays_set_points(two_tunes):
    (a, _), _ = two_tunes
    first = (a / 'trials.csv').read_text().splitlines()[1].split(',')
    head = (a / 'trials.csv').read_text().splitlines()[0].split(',')
    today = space.defaults(SPEC.knobs, controller_settings(load_scenario(SPEC.scenario, list(SPEC.fixed))))
    for k in SPEC.knobs:          # the controller's defaults change under this test: compare with them, not numbers
        assert float(first[head.index(k.name)]) == today[k.name], k.name


def test_resume_runs_only_what_is_missing(two_tunes):
    (a, _), _ = two_tunes
    with pytest.raises(TuneError, match='--resume'):
        run_tune(SPEC, str(a), STAGES, workers=1, progress=False)
    assert run_tune(SPEC, str(a), STAGES, workers=1, resume=True, progress=False)['trials_run'] == 0
    # an interrupt that left a trial RUNNING: failed on resume, its set-points asked again first
    studies = open_studies(SPEC, str(a), {})
    stale = studies[22.0].ask()
    params = space.suggest(stale, SPEC.knobs)
    out = run_tune(replace(SPEC, trials=4), str(a), STAGES, workers=1, resume=True, progress=False)
    assert out['trials_run'] == 1
    trials = open_studies(SPEC, str(a), {})[22.0].trials
    assert trials[stale.number].state.name == 'FAIL'
    assert trials[-1].state.name == 'COMPLETE' and trials[-1].params == params
    with pytest.raises(TuneError, match='other settings'):
        run_tune(replace(SPEC, seeds=(2,)), str(a), STAGES, workers=1, resume=True, progress=False)
