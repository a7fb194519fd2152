"""Real-time scheduling for the nodes whose timing is safety (driver, sim, controller, estimator).

On a shared laptop a Python node under SCHED_OTHER waits behind every other busy process (its watchdog
late, its deadlines missed: docs/reliability.md). SCHED_FIFO puts these threads ahead of ordinary work,
and Linux's RT throttling (sched_rt_runtime_us, 95 % by default) keeps a runaway from locking the machine.

Plain Python, no rclpy. Called from the thread that will spin the node's executor: that thread and
those it starts later inherit the policy. With all_threads the threads already running get it too:
the DDS receive threads, which deliver a command to the driver (docs/perf/driver.md). Needs root or
CAP_SYS_NICE; refused, the node runs on normally and says so.
"""
from __future__ import annotations

import os

from kite_common.params import ParamSpec

MAX_PRIORITY = 99


def realtime_spec(default: int) -> ParamSpec:
    """The `realtime_priority` parameter every timing-critical node declares."""
    return ParamSpec('realtime_priority', default, 'SCHED_FIFO priority of the executor thread (0: normal '
                     'scheduling); needs root or CAP_SYS_NICE, refused: normal scheduling, logged', 0, MAX_PRIORITY,
                     read_only=True)


def _threads() -> list:
    try:
        return [int(t) for t in os.listdir('/proc/self/task')]
    except OSError:
        return [0]


def request_realtime(priority: int, all_threads: bool = False) -> str:
    """Put the calling thread (and those it starts) under SCHED_FIFO at priority (1-99; 0: leave as is);
    all_threads: every thread of the process now running as well.

    Returns a one-line description of the scheduling obtained, for the log and /diagnostics.
    """
    if priority <= 0:
        return 'normal scheduling'
    if priority > MAX_PRIORITY:
        raise ValueError(f'realtime priority {priority} is out of range: allowed [0, {MAX_PRIORITY}]')
    try:
        for tid in (_threads() if all_threads else [0]):
            os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))  # Linux: per thread
    except (PermissionError, OSError) as exc:
        return f'SCHED_FIFO {priority} refused ({exc.strerror}): normal scheduling'
    return f'SCHED_FIFO {priority}' + (' (all threads)' if all_threads else '')


def current_policy() -> str:
    policy = os.sched_getscheduler(0)
    if policy == os.SCHED_FIFO:
        return f'SCHED_FIFO {os.sched_getparam(0).sched_priority}'
    return 'normal scheduling'
