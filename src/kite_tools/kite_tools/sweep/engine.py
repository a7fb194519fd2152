"""The engine: Dask distributed. A local cluster of worker processes by default (one thread each: a batch run
is pure Python), or any running Dask scheduler (`dask scheduler` + `dask worker`, Kubernetes, SLURM) by its
address. The runs are submitted as tasks and come back as they finish; nothing here queues or retries work
itself (Dask reschedules the tasks of a worker that dies, and gives up on a task after its allowed failures:
that run becomes a row with status `lost`).
"""
from __future__ import annotations

import contextlib
import logging
import os
import uuid
from typing import Callable, Iterator, Optional, Sequence, Tuple

from kite_tools.sweep.cases import Case
from kite_tools.sweep.runner import RunResult, run_case


@contextlib.contextmanager
def dask_client(workers: Optional[int] = None, scheduler: Optional[str] = None) -> Iterator[object]:
    """A Client on the scheduler at `scheduler` (tcp://HOST:8786), else on a local cluster of `workers`
    processes (default: the machine's cores)."""
    from dask.distributed import Client, LocalCluster
    if scheduler:
        client = Client(scheduler, timeout='30s')
        try:
            yield client
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=':0',
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client


def worker_count(client) -> int:
    return len(client.scheduler_info(n_workers=-1).get('workers', {}))


def run_cases(client, cases: Sequence[Case], fn: Callable[[Case], RunResult] = run_case) -> Iterator[
        Tuple[Case, RunResult]]:
    """Each case on the cluster; (case, result) in the order they finish. A task the engine could not complete
    gives a result with status `lost` and the engine's error."""
    from dask.distributed import as_completed
    token = uuid.uuid4().hex[:8]
    futures = client.map(fn, list(cases), key=[f'kite-run-{i}-{c.case_id}-{token}' for i, c in enumerate(cases)],
                         pure=False)
    by_key = {f.key: c for f, c in zip(futures, cases, strict=True)}
    try:
        for fut in as_completed(futures):
            case = by_key[fut.key]
            if fut.status == 'finished':
                yield case, fut.result()
            else:
                exc = fut.exception()
                yield case, RunResult(case.case_id, {'status': 'lost', 'error': f'{type(exc).__name__}: {exc}'},
                                      0.0, '')
            fut.release()
    finally:
        client.cancel(futures)


def progress_bar(total: int, enabled: bool = True, desc: str = 'runs'):
    """tqdm on stderr: runs done of the total, failures, elapsed and time left."""
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit='run', disable=not enabled, dynamic_ncols=True,
                bar_format='{desc}: {n_fmt}/{total_fmt} done {bar} {postfix} [{elapsed} elapsed, {remaining} left]',
                postfix='0 failed')


def run_with_progress(client, cases: Sequence[Case], on_result: Callable[[Case, RunResult], None],
                      progress: bool = True, desc: str = 'runs') -> int:
    """Run the cases, calling on_result for each as it finishes; returns the number that failed."""
    failed = 0
    with progress_bar(len(cases), progress, desc) as bar:
        for case, res in run_cases(client, cases):
            failed += res.row.get('status') != 'ok'
            on_result(case, res)
            bar.set_postfix_str(f'{failed} failed', refresh=False)
            bar.update(1)
    return failed

