"""One run of a sweep, as a Dask worker executes it: a deterministic kite_tools.batch.run, its summary
flattened into a row, with the figures the tuner's constraints need from its trace (Table 7.5's tension limits,
stall and crash seconds) where the summary does not already hold them under the same names, and the same figures
over the measured cycles only (`in_cycles.*`: after the warm-up, the window of the mean powers).

A run that raises is a row with status `error` and the exception's text, never a lost sweep. The row holds only
what the run computed (no wall time, no host): the same case gives the same row, bit for bit, wherever it ran;
the wall time and the worker go beside it (RunResult), into the journal, not into the table.
"""
from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Sequence

from kite_model.contract import EVENT_CRASH, EVENT_SLACK, EVENT_STALL, MODE_ADAPTIVE, MODE_AUTO
from kite_tools.sweep.cases import Case, scenario_sha256

TENSION_MAX_N = 150.0       # thesis Table 7.5, practical limits of the RMIT kite generator
TENSION_MIN_N = 5.0
CYCLING = (MODE_AUTO, MODE_ADAPTIVE)   # the trace's mode values of the relay's cycle
NOT_RESULTS = ('realtime_factor',)  # wall-time figures: not part of a row (they differ run to run)


@dataclass
class RunResult:
    case_id: str
    row: Dict[str, Any]
    wall_s: float
    worker: str


def flatten(d: Mapping[str, Any], prefix: str = '') -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(flatten(v, f'{prefix}{k}.'))
        elif isinstance(v, (list, tuple)):
            out[f'{prefix}{k}'] = '[' + ','.join(repr(x) for x in v) + ']'
        else:
            out[f'{prefix}{k}'] = v
    return out


def trace_figures(trace: Mapping[str, list]) -> Dict[str, Any]:
    """Over the cycling samples: the largest true tension and the seconds outside Table 7.5's 5-150 N; over the
    whole run: seconds with the plant's stall and crash events."""
    t, tension, mode, events = trace['t'], trace['tension'], trace['mode'], trace['events']
    dt = t[1] - t[0] if len(t) > 1 else 0.0
    high = low = stall = crash = 0
    t_max = -math.inf
    for k in range(len(t)):
        if mode[k] in CYCLING:
            t_max = max(t_max, tension[k])
            high += tension[k] > TENSION_MAX_N
            low += tension[k] < TENSION_MIN_N
        stall += bool(events[k] & EVENT_STALL)
        crash += bool(events[k] & EVENT_CRASH)
    return {'max_tension_n': t_max if math.isfinite(t_max) else None, 'tension_above_150n_s': high * dt,
            'tension_below_5n_s': low * dt, 'stall_time_s': stall * dt, 'crash_time_s': crash * dt}


def in_cycles(trace: Mapping[str, list], cycles: Sequence[Any], skip: int) -> Dict[str, Any]:
    """The same figures over the measured cycles only (after the warm-up ones, as the mean powers): the start's
    transient is the scenario's held start, not the set-points'. Also slack seconds, the rms main current and the
    largest angle of attack there. Empty without a measured cycle."""
    use = list(cycles)[skip:]
    if not use:
        return {}
    t0, t1 = use[0].start_time_s, use[-1].start_time_s + use[-1].duration_s
    ks = [k for k, tk in enumerate(trace['t']) if t0 <= tk < t1]
    sub = {key: [trace[key][k] for k in ks] for key in ('t', 'tension', 'mode', 'events', 'main_i', 'alpha')}
    out = trace_figures(sub)
    dt = trace['t'][1] - trace['t'][0] if len(trace['t']) > 1 else 0.0
    out['slack_time_s'] = sum(1 for e in sub['events'] if e & EVENT_SLACK) * dt
    out['main_current_rms_a'] = math.sqrt(sum(i * i for i in sub['main_i']) / len(ks)) if ks else None
    out['max_alpha_deg'] = math.degrees(max(sub['alpha'])) if ks else None
    return out


def result_row(case: Case) -> Dict[str, Any]:
    """The run's row (raises on a bad case): the batch summary flattened, then the trace's figures."""
    from kite_tools.batch import run
    here = scenario_sha256(case.scenario)
    if here != case.scenario_sha256:
        raise RuntimeError(f'scenario {case.scenario!r} on this worker ({socket.gethostname()}) is not the text '
                           f'the sweep was made from (sha256 {here[:12]} != {case.scenario_sha256[:12]})')
    result = run(case.scenario, case.duration_s, case.overrides, skip_cycles=case.skip_cycles, keep_trace=True)
    row = {k: v for k, v in flatten(result.summary).items() if k not in NOT_RESULTS}
    for k, v in trace_figures(result.trace).items():
        row.setdefault(k, v)
    row.update(flatten({'in_cycles': in_cycles(result.trace, result.cycles, case.skip_cycles)}))
    return row


def run_case(case: Case) -> RunResult:
    """What a worker runs: never raises for the case's own failure."""
    t0 = time.perf_counter()
    try:
        row = {'status': 'ok', 'error': ''}
        row.update(result_row(case))
    except Exception as exc:  # noqa: BLE001 - a failing run is a row with its error
        row = {'status': 'error', 'error': f'{type(exc).__name__}: {exc}'.replace('\n', ' ')}
    return RunResult(case.case_id, row, time.perf_counter() - t0, f'{socket.gethostname()}:{os.getpid()}')
