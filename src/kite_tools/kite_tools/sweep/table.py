"""A sweep's results on disk: the journal (runs.jsonl, one line per finished run, appended as each finishes, so
an interrupted sweep keeps what it did) and the table (sweep.csv, one row per case in the sweep's order).

The table's columns: case_index, case_id, status (ok | error: the run raised | lost: the engine could not run
it), error, the scenario file's sha256, the git commit, the overrides, one column per axis, then the batch
summary flattened (kite sim --json's keys, without the wall-time realtime_factor) and the trace's figures
(runner.trace_figures). Floats are written with repr (they read back to the same bits).
"""
from __future__ import annotations

import csv
import hashlib
import json
import os
import subprocess
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Sequence

from kite_tools.sweep.cases import Case
from kite_tools.sweep.runner import RunResult

JOURNAL, TABLE = 'runs.jsonl', 'sweep.csv'
LEAD = ('case_index', 'case_id', 'status', 'error', 'scenario_file_sha256', 'git_commit', 'overrides')
REDO = ('lost',)        # statuses --resume runs again (an `error` is the run's own: it would fail again)


def _git(here: Path, *args: str) -> bytes:
    return subprocess.run(['git', '-C', str(here), *args], capture_output=True, timeout=60, check=True).stdout


def git_commit() -> str:
    """HEAD of the source tree this code runs from; when src/ differs from it, `-dirty:` and a hash of the
    difference (the diff and the untracked files), so rows computed by other uncommitted code can be told apart."""
    here = Path(__file__).resolve().parent
    try:
        head = _git(here, 'rev-parse', 'HEAD').decode().strip()
        top = Path(_git(here, 'rev-parse', '--show-toplevel').decode().strip())
        h = hashlib.sha256(_git(top, 'diff', 'HEAD', '--binary', '--', 'src'))
        for name in sorted(_git(top, 'ls-files', '--others', '--exclude-standard', '--', 'src').decode().split('\n')):
            if name and (top / name).is_file():
                h.update(name.encode() + b'\0' + (top / name).read_bytes())
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
    clean = h.hexdigest() == hashlib.sha256().hexdigest()
    return head if clean else f'{head}-dirty:{h.hexdigest()[:12]}'



class Journal:
    def __init__(self, directory: str):
        self.path = os.path.join(directory, JOURNAL)

    def exists(self) -> bool:
        return os.path.exists(self.path)

    def load(self) -> Dict[str, Dict[str, Any]]:
        """case_id -> its last entry (a re-run of a lost row replaces it). A line cut by an interrupt is ignored."""
        out: Dict[str, Dict[str, Any]] = {}
        if not self.exists():
            return out
        with open(self.path, encoding='utf-8') as f:
            for line in f:
                try:
                    entry = json.loads(line)
                except json.JSONDecodeError:
                    continue
                out[entry['case_id']] = entry
        return out

    def reset(self) -> None:
        os.makedirs(os.path.dirname(self.path) or '.', exist_ok=True)
        open(self.path, 'w', encoding='utf-8').close()

    def append(self, case: Case, res: RunResult, commit: str) -> Dict[str, Any]:
        entry = {'case_id': case.case_id, 'case_index': case.index, 'overrides': list(case.overrides),
                 'git_commit': commit, 'wall_s': res.wall_s, 'worker': res.worker, 'row': res.row}
        with open(self.path, 'a', encoding='utf-8') as f:
            f.write(json.dumps(entry, allow_nan=True) + '\n')
            f.flush()
            os.fsync(f.fileno())
        return entry


def table_rows(cases: Sequence[Case], entries: Mapping[str, Mapping[str, Any]]) -> List[Dict[str, Any]]:
    """The table's rows, in the sweep's case order, for the cases that have an entry."""
    rows = []
    for c in cases:
        e = entries.get(c.case_id)
        if e is None:
            continue
        row: Dict[str, Any] = {'case_index': c.index, 'case_id': c.case_id, 'scenario_file_sha256': c.scenario_sha256,
                               'git_commit': e['git_commit'], 'overrides': ' '.join(c.overrides)}
        row.update(dict(c.axes))
        row.update(e['row'])
        rows.append(row)
    return rows


def columns(rows: Iterable[Mapping[str, Any]], lead: Sequence[str] = LEAD) -> List[str]:
    cols = list(lead)
    for r in rows:
        cols.extend(k for k in r if k not in cols)
    return cols


def cell(v: Any) -> str:
    if v is None:
        return ''
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(path: str, rows: Sequence[Mapping[str, Any]], lead: Sequence[str] = LEAD) -> None:
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8', newline='') as f:
        w = csv.writer(f, lineterminator='\n')
        cols = columns(rows, lead)
        w.writerow(cols)
        for r in rows:
            w.writerow([cell(r.get(k)) for k in cols])
    os.replace(tmp, path)


def read_csv(path: str) -> List[Dict[str, str]]:
    with open(path, encoding='utf-8', newline='') as f:
        return list(csv.DictReader(f))
