"""`kite sweep` on Dask: the same table bit for bit from a local cluster of 1 and of 2 workers and from a
`dask scheduler` + two `dask worker` processes on localhost; an interrupted sweep resumed with --resume runs
only the rows it lacks. Short runs (a few simulated seconds to two minutes): the long sweep is
benchmarks/bench_sweep.py. Nothing here depends on wall time; every wait has a deadline."""
import json
import os
import signal
import socket
import sys

import pytest

from kite_tools.cli.main import main
from kite_tools.sweep.table import read_csv

from helpers.procs import Proc, kite_cli, wait_for

pytestmark = pytest.mark.integration

# a 25 m relay so that 45 simulated seconds hold whole cycles (their powers are in the table too)
GRID = ['--scenario', 'thesis-6.4c', '--grid', 'wind.speed_mps=22,25', '--grid', 'controller.mode=auto,adaptive',
        '--set', 'wind.noise_psd=[0.05,0.05,0.005]', '--set', 'controller.cycle.cable_max_m=105',
        '--set', 'controller.adaptive.cable_max_m=105', '--duration', '45', '--skip-cycles', '0', '--no-progress']


def _sweep(out, *extra) -> int:
    return main(['sweep', *GRID, '--out', str(out), *extra])


def _table(out):
    """The table's text but the git_commit column (provenance: others edit this tree while the tests run, and
    the column carries a hash of the uncommitted change), which must still be filled in on every row."""
    rows = read_csv(str(out / 'sweep.csv'))
    assert all(r.pop('git_commit') for r in rows)
    return rows


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


@pytest.fixture(scope='module')
def local_tables(tmp_path_factory):
    one, two = tmp_path_factory.mktemp('w1'), tmp_path_factory.mktemp('w2')
    assert _sweep(one, '--workers', '1', '--no-plots') == 0
    assert _sweep(two, '--workers', '2') == 0
    return one, two


def test_one_and_two_local_workers_give_the_same_table(local_tables):
    one, two = local_tables
    assert _table(one) == _table(two)
    rows = _table(one)
    assert len(rows) == 4 and all(r['status'] == 'ok' and int(r['cycles']) >= 1 for r in rows)
    assert (two / 'power_curve.png').stat().st_size > 10000
    assert all(e['worker'] for e in _journal(two))


def test_a_dask_scheduler_and_two_workers_on_localhost_give_the_same_table(local_tables, tmp_path):
    port = _free_tcp_port()
    address = f'tcp://127.0.0.1:{port}'
    dask = os.path.join(os.path.dirname(sys.executable), 'dask')
    procs = [Proc([dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port), '--no-dashboard'],
                  name='dask-scheduler')]
    try:
        procs += [Proc([dask, 'worker', address, '--nthreads', '1', '--no-dashboard', '--name', f'w{i}'],
                       name=f'dask-worker-{i}') for i in range(2)]
        from dask.distributed import Client
        assert wait_for(lambda: _workers(address) == 2, 90.0, poll_s=0.5), [p.output()[-2000:] for p in procs]
        assert _sweep(tmp_path, '--scheduler', address, '--no-plots') == 0
        with Client(address, timeout='10s') as c:
            assert len(c.scheduler_info(n_workers=-1)['workers']) == 2
    finally:
        for p in reversed(procs):
            p.stop(10.0)
    assert _table(tmp_path) == _table(local_tables[0])
    assert len({e['worker'] for e in _journal(tmp_path)}) >= 1


def _journal(out):
    return [json.loads(line) for line in (out / 'runs.jsonl').read_text().splitlines()]


def _workers(address: str) -> int:
    from dask.distributed import Client
    try:
        with Client(address, timeout='2s') as c:
            return len(c.scheduler_info(n_workers=-1)['workers'])
    except OSError:
        return 0


def test_interrupted_sweep_resumes_with_only_the_missing_rows(tmp_path):
    args = [kite_cli(), 'sweep', '--scenario', 'thesis-6.4c', '--grid', 'wind.speed_mps=20,22,25,28',
            '--duration', '120', '--workers', '1', '--no-plots', '--no-progress', '--out', str(tmp_path)]
    journal = tmp_path / 'runs.jsonl'
    p = Proc(args, name='kite-sweep')
    try:
        assert wait_for(lambda: journal.exists() and journal.read_text().count('\n') >= 1, 120.0, poll_s=0.05), \
            p.output()
        p.signal(signal.SIGINT)
        assert p.wait(60.0) == 130, p.output()
    finally:
        p.stop()
    done = journal.read_text().count('\n')
    assert 1 <= done < 4, p.output()
    assert 'interrupted' in p.output()
    r = Proc(args + ['--resume'], name='kite-sweep-resume')
    assert r.wait(240.0) == 0, r.output()
    assert f'ran {4 - done} (0 failed), {done} already in the journal' in r.output()
    entries = _journal(tmp_path)
    assert len(entries) == 4 and len({e['case_id'] for e in entries}) == 4
