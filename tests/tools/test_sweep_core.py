"""`kite sweep` without a cluster: axes, cases and their ids, the row of a run (and of a failing one), the
journal, the table, resume, and the figures. The runs here go through runner.run_case in this process; the
Dask engine has its own tests (test_sweep_dask.py)."""
import csv

import pytest

from kite_tools.sweep import plots
from kite_tools.sweep.cases import build_cases, load_cases_file, parse_axis, split_values
from kite_tools.sweep.core import SweepError, pending, run_sweep
from kite_tools.sweep.runner import run_case
from kite_tools.sweep.table import Journal, read_csv, table_rows, write_csv


def test_axes_ranges_lists_and_brackets():
    assert parse_axis('wind.speed_mps=14:18:1') == ('wind.speed_mps', ['14', '15', '16', '17', '18'])
    assert parse_axis('w=20:21:0.5')[1] == ['20', '20.5', '21']
    assert parse_axis('controller.mode=auto,adaptive') == ('controller.mode', ['auto', 'adaptive'])
    assert split_values('[0.05,0.05,0.005],[0,0,0]') == ['[0.05,0.05,0.005]', '[0,0,0]']
    for bad in ('nokey', 'k=', 'k=3:1:1', 'k=1:2:0', 'k=a,,b'):
        with pytest.raises(ValueError):
            parse_axis(bad)


def test_grid_product_order_fixed_overrides_and_stable_ids():
    cases = build_cases('thesis-6.4c', ['wind.speed_mps=20,22', 'controller.mode=auto,adaptive'],
                        fixed=['estimator=lag'], duration_s=30.0)
    assert [c.axes for c in cases] == [(('wind.speed_mps', '20'), ('controller.mode', 'auto')),
                                       (('wind.speed_mps', '20'), ('controller.mode', 'adaptive')),
                                       (('wind.speed_mps', '22'), ('controller.mode', 'auto')),
                                       (('wind.speed_mps', '22'), ('controller.mode', 'adaptive'))]
    assert cases[0].overrides == ('estimator=lag', 'wind.speed_mps=20', 'controller.mode=auto')
    again = build_cases('thesis-6.4c', ['wind.speed_mps=20,22', 'controller.mode=auto,adaptive'],
                        fixed=['estimator=lag'], duration_s=30.0)
    assert [c.case_id for c in cases] == [c.case_id for c in again]
    assert len({c.case_id for c in cases}) == 4
    longer = build_cases('thesis-6.4c', ['wind.speed_mps=20'], fixed=['estimator=lag'], duration_s=31.0)
    assert longer[0].case_id != cases[0].case_id
    with pytest.raises(ValueError, match='same run'):
        build_cases('thesis-6.4c', ['wind.speed_mps=20,20'])


def test_cases_file(tmp_path):
    f = tmp_path / 'cases.yaml'
    f.write_text('scenario: thesis-6.4c\nduration_s: 20\nset: [estimator=lag]\ncases:\n'
                 '  - {wind.speed_mps: 22, controller.mode: adaptive}\n'
                 '  - {wind.speed_mps: 25.5, wind.noise_psd: [0.05, 0.05, 0.005]}\n')
    head, listed = load_cases_file(str(f))
    assert head == {'scenario': 'thesis-6.4c', 'duration_s': 20, 'set': ['estimator=lag']}
    assert listed[1] == [('wind.speed_mps', '25.5'), ('wind.noise_psd', '[0.05, 0.05, 0.005]')]
    cases = build_cases('thesis-6.4c', ['wind.seed=1,2'], head['set'], listed, 20.0)
    assert len(cases) == 4 and cases[3].overrides[-1] == 'wind.seed=2'
    (tmp_path / 'bad.yaml').write_text('cases: 3\n')
    with pytest.raises(ValueError):
        load_cases_file(str(tmp_path / 'bad.yaml'))


def test_a_failing_run_is_a_row_with_its_error():
    bad = build_cases('thesis-6.4c', ['controller.mode=bogus'], duration_s=5.0)[0]
    res = run_case(bad)
    assert res.row['status'] == 'error' and 'bogus' in res.row['error']
    tampered = bad.__class__(0, bad.scenario, '0' * 64, bad.overrides, bad.axes, 5.0)
    assert 'not the text' in run_case(tampered).row['error']


def test_row_holds_summary_and_trace_figures_but_no_wall_time():
    case = build_cases('thesis-6.4c', ['wind.speed_mps=22'], duration_s=20.0, skip_cycles=0)[0]
    row = run_case(case).row
    assert row['status'] == 'ok' and row['mode'] == 'auto'
    for k in ('mean_elec_power_w', 'max_tension_n', 'tension_below_5n_s', 'stall_time_s', 'crash_time_s'):
        assert k in row, k
    assert 'realtime_factor' not in row
    assert run_case(case).row == row          # deterministic, in full


class _Inline:
    """A stand-in for the Dask client's map/as_completed, for run_sweep's own logic (journal, resume)."""


def test_journal_table_resume_and_refusal(tmp_path, monkeypatch):
    from kite_tools.sweep import engine
    cases = build_cases('thesis-6.4c', ['wind.speed_mps=20,22,25', 'controller.mode=bogus'], duration_s=5.0)
    ran = []

    def inline(client, todo, on_result, progress=True, desc='runs'):
        for c in todo:
            ran.append(c.case_id)
            on_result(c, run_case(c))
        return 0
    monkeypatch.setattr(engine, 'run_with_progress', inline)
    out = run_sweep(cases[:2], str(tmp_path), client=_Inline(), figures=False)
    assert out.ran == 2 and [r['case_index'] for r in out.rows] == [0, 1]
    with pytest.raises(SweepError, match='--resume'):
        run_sweep(cases, str(tmp_path), client=_Inline(), figures=False)
    assert [c.case_id for c in pending(cases, Journal(str(tmp_path)))] == [cases[2].case_id]
    ran.clear()
    out = run_sweep(cases, str(tmp_path), client=_Inline(), resume=True, figures=False)
    assert ran == [cases[2].case_id] and out.skipped == 2 and len(out.rows) == 3
    rows = read_csv(out.table)
    assert [r['status'] for r in rows] == ['error'] * 3 and rows[0]['wind.speed_mps'] == '20'
    assert rows[0]['git_commit'] and len(rows[0]['scenario_file_sha256']) == 64


def test_table_round_trips_floats_and_figures_are_drawn(tmp_path):
    cases = build_cases('thesis-6.4c', ['controller.mode=auto,adaptive'], duration_s=30.0, skip_cycles=0)
    j = Journal(str(tmp_path))
    j.reset()
    for c in cases:
        j.append(c, run_case(c), 'abc')
    rows = table_rows(cases, j.load())
    write_csv(str(tmp_path / 't.csv'), rows)
    with open(tmp_path / 't.csv', newline='') as f:
        back = list(csv.DictReader(f))
    assert float(back[1]['max_tension_n']) == rows[1]['max_tension_n']
    paths = plots.draw_all(str(tmp_path), rows, ['controller.mode'])
    assert [p.rsplit('/', 1)[1] for p in paths] == list(plots.FILES)
    assert all((tmp_path / f).stat().st_size > 10000 for f in plots.FILES)


def test_every_tunable_set_point_is_a_controller_parameter_within_its_range():
    from kite_control.control.settings import param_specs
    from kite_tools.tune import space
    known = {s.name for s in param_specs()}
    assert [k.name for k in space.SPACE if k.name not in known] == []
    space.check_space(space.knobs())
    defaults = space.defaults(space.knobs())
    assert all(k.lo <= defaults[k.name] <= k.hi for k in space.knobs())
    assert space.overrides({'adaptive.retrieve_tension_n': 12.0}) == ['controller.adaptive.retrieve_tension_n=12.0']
