"""CPU scheduling for the sim node's process: real-time if allowed, else a lower niceness (no rclpy)."""
import os

from kite_common.realtime import request_realtime


def ask_cpu(log, rt_priority: int, nice: int) -> str:
    """Scheduling for this process's threads (the stepping one, the executor's and the DDS receive
    threads); returns what was granted. Why all of them, and why that is safe: docs/sim.md, "Sim node scheduling"."""
    if rt_priority > 0:
        got = request_realtime(rt_priority, all_threads=True)
        if 'refused' not in got:
            return got
        log.warning(f'realtime_priority {rt_priority}: {got}; trying nice {nice}')

    try:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
    except OSError as exc:
        log.warning(f'nice {nice} refused ({exc.strerror}): normal scheduling')
    return f'nice {os.getpriority(os.PRIO_PROCESS, 0)}'
