"""kite_common.realtime: SCHED_FIFO for the executor thread, or a clear refusal (no rclpy)."""
import os
import threading

import pytest

from kite_common.realtime import MAX_PRIORITY, current_policy, realtime_spec, request_realtime


def _in_thread(fn):
    out = {}
    t = threading.Thread(target=lambda: out.setdefault('r', fn()))
    t.start()
    t.join()
    return out['r']


def test_zero_leaves_scheduling_alone():
    assert _in_thread(lambda: (request_realtime(0), current_policy())) == ('normal scheduling', 'normal scheduling')


def test_fifo_is_granted_to_root_or_refused_with_the_reason():
    said, policy = _in_thread(lambda: (request_realtime(5), current_policy()))
    if os.geteuid() == 0:
        assert said == policy == 'SCHED_FIFO 5'
    else:
        assert said.startswith('SCHED_FIFO 5 refused (') and said.endswith('normal scheduling')
    assert current_policy() == 'normal scheduling'   # only the calling thread changed


def test_priority_out_of_range_is_refused_naming_the_range():
    with pytest.raises(ValueError, match=r'\[0, 99\]'):
        request_realtime(MAX_PRIORITY + 1)


def test_the_parameter_carries_its_range():
    spec = realtime_spec(20)
    assert (spec.name, spec.default, spec.min, spec.max, spec.read_only) == ('realtime_priority', 20, 0, 99, True)


@pytest.mark.skipif(os.geteuid() != 0, reason='SCHED_FIFO needs root or CAP_SYS_NICE')
def test_all_threads_reaches_threads_already_running():
    import subprocess
    import sys
    # in a child process: the policy of every thread, after one asked for all threads
    code = ('import os, threading, time\n'
            'from kite_common.realtime import request_realtime\n'
            'ev = threading.Event(); t = threading.Thread(target=ev.wait); t.start()\n'
            'print(request_realtime(7, all_threads=True))\n'
            'print(sorted({os.sched_getscheduler(int(x)) for x in os.listdir("/proc/self/task")}))\n'
            'ev.set(); t.join()\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, check=True).stdout.split('\n')
    assert out[0] == 'SCHED_FIFO 7 (all threads)'
    assert out[1] == f'[{os.SCHED_FIFO}]'
