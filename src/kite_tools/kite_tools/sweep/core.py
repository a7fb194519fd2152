"""A sweep: its cases run on Dask, journalled as they finish, the table and the figures written at the end (also
after an interrupt, with the rows done so far). `--resume` runs only the cases the journal does not hold (and
the `lost` ones); without it an existing sweep in the folder is refused unless `fresh` is asked for.
"""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence

from kite_tools.sweep import engine, plots
from kite_tools.sweep.cases import Case
from kite_tools.sweep.table import REDO, TABLE, Journal, git_commit, table_rows, write_csv


class SweepError(RuntimeError):
    pass


@dataclass
class SweepOutcome:
    rows: List[Dict[str, Any]]
    ran: int
    skipped: int
    failed: int
    interrupted: bool
    wall_s: float
    table: str
    figures: List[str] = field(default_factory=list)
    other_code: int = 0               # rows the journal holds from another commit or uncommitted change


    def line(self) -> str:
        ok = sum(r['status'] == 'ok' for r in self.rows)
        what = 'interrupted: ' if self.interrupted else ''
        other = f' ({self.other_code} of them computed by other code: see git_commit)' if self.other_code else ''
        return (f'{what}{len(self.rows)} rows ({ok} ok, {len(self.rows) - ok} failed); ran {self.ran} '
                f'({self.failed} failed), {self.skipped} already in the journal{other}; {self.wall_s:.1f} s; '
                f'table {self.table}')


def pending(cases: Sequence[Case], journal: Journal) -> List[Case]:
    done = journal.load()
    return [c for c in cases if c.case_id not in done or done[c.case_id]['row'].get('status') in REDO]


def _prepare(out_dir: str, resume: bool, fresh: bool) -> Journal:
    journal = Journal(out_dir)
    if journal.exists() and not (resume or fresh):
        raise SweepError(f'{out_dir} already holds a sweep ({journal.path}): --resume to run only its missing rows, '
                         f'--fresh to start again')
    if fresh or not journal.exists():
        journal.reset()
    return journal


def _write_meta(out_dir: str, cases: Sequence[Case], info: Dict[str, Any]) -> None:
    meta = {'scenario': cases[0].scenario if cases else None, 'cases': len(cases), **info,
            'axes': sorted({k for c in cases for k, _ in c.axes}),
            'argv': sys.argv}
    with open(os.path.join(out_dir, 'sweep.json'), 'w', encoding='utf-8') as f:
        json.dump(meta, f, indent=1)


def run_sweep(cases: Sequence[Case], out_dir: str, workers: Optional[int] = None, scheduler: Optional[str] = None,
              resume: bool = False, fresh: bool = False, progress: bool = True, figures: bool = True,
              client=None) -> SweepOutcome:
    """Run what the journal in out_dir lacks; write sweep.csv (and the PNGs). An existing `client` is used as
    it is (workers / scheduler then ignored)."""
    t0 = time.perf_counter()
    os.makedirs(out_dir, exist_ok=True)
    journal = _prepare(out_dir, resume, fresh)
    todo = pending(cases, journal)
    commit, failed, interrupted, ran = git_commit(), 0, False, []

    def record(case: Case, res) -> None:
        journal.append(case, res, commit)
        ran.append(case.case_id)

    try:
        if todo and client is not None:
            failed = engine.run_with_progress(client, todo, record, progress)
        elif todo:
            with engine.dask_client(workers, scheduler) as c:
                failed = engine.run_with_progress(c, todo, record, progress)
    except KeyboardInterrupt:
        interrupted = True
    rows = table_rows(cases, journal.load())
    table = os.path.join(out_dir, TABLE)
    write_csv(table, rows)
    axis_keys = sorted({k for c in cases for k, _ in c.axes})
    pngs = plots.draw_all(out_dir, rows, axis_keys) if figures else []
    wall = time.perf_counter() - t0
    _write_meta(out_dir, cases, {'git_commit': commit, 'ran': len(ran), 'wall_s': wall, 'interrupted': interrupted,
                                 'workers': workers, 'scheduler': scheduler})
    other = sum(1 for r in rows if r['git_commit'] != commit)
    return SweepOutcome(rows, len(ran), len(cases) - len(todo), failed, interrupted, wall, table, pngs, other)
