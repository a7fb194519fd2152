"""The simulated graph in AUTO for KITE_SOAK_S seconds of real time (default 3600, one simulated hour):
memory growth per node < 5 % (RSS from /proc after a warm-up vs the end), < 0.1 % missed control
deadlines (a /winch/command interval above 1.5 control periods, from the commands' own stamps in the
bag), and a complete bag (every /winch/command sequence number the controller sent is in it)."""
import os
import time

import pytest
from rel_graph import Graph
from rel_results import record

SOAK_S = float(os.environ.get('KITE_SOAK_S', '3600'))
# the suite's 300 s per-test timeout would end the hour: start-up, the run and the bag check get their own
pytestmark = [pytest.mark.soak, pytest.mark.timeout(SOAK_S + 900)]
CONTROL_PERIOD_S = 1.0 / 50.0          # the controller's default control_rate_hz
# extra winch_driver parameters, e.g. "storage_speed_hold_s:=0.5" (docs/reliability.md says why one was needed)
DRIVER_PARAMS = os.environ.get('KITE_SOAK_DRIVER_PARAMS', '').split()


def rss_kb(pid: int) -> int:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    return 0


def rearm(g) -> None:
    """What the operator does after a fault: e-stop rearm, STOP, AUTO (each retried until accepted)."""
    from kite_interfaces.msg import ControllerStatus as CS
    # a motor the trips left hot refuses the rearm until its I^2t state has cooled (minutes at 900 s): ask once a second
    deadline = time.monotonic() + 600.0
    while not g.estop(rearm=True).success:
        assert time.monotonic() < deadline, g.logs()
        time.sleep(1.0)   # a poll interval, not a synchronisation
    assert g.set_mode(CS.MODE_STOP).accepted
    assert g.w.wait_for(lambda: g.set_mode(CS.MODE_AUTO).accepted, 60.0), g.w.last('/controller/status')
    g.w.wait_for_message('/controller/status', 10.0, where=lambda m: m.mode == CS.MODE_AUTO)


def test_soak_auto(tmp_path):
    from rclpy.serialization import deserialize_message

    from kite_control.bag.mcap_reader import open_bag
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import WinchCommand
    g = Graph(str(tmp_path), driver_args=[a for kv in DRIVER_PARAMS for a in ('-p', kv)]).start('soak_watcher')
    base, last, faults, cycles, rate = {}, {}, [], None, []   # faults: unplanned FAULTs, re-armed so the run goes on
    t0 = time.monotonic()
    ended = None              # why the hour ended early: the figures gathered so far are still recorded below
    try:
        g.wait_cycling()
        t0 = time.monotonic()
        warm = t0 + min(120.0, 0.1 * SOAK_S)
        while time.monotonic() - t0 < SOAK_S:
            time.sleep(5.0)
            for n, p in g.procs.items():
                assert p.alive(), (n, g.logs())
                kb = rss_kb(p.pid)
                if time.monotonic() >= warm and n not in base:
                    base[n] = kb
                last[n] = kb
            st = g.w.last('/controller/status')
            if st.mode != CS.MODE_AUTO:
                faults.append((round(time.monotonic() - t0, 1), st.last_transition_reason))
                rearm(g)
        diag = g.wait_diag('controller', 'control_rate_hz', time.time(), 5.0, min_level=0)
        rate = [kv.value for s in diag.status for kv in s.values if kv.key == 'control_rate_hz'] if diag else []
    except AssertionError as e:
        ended = e
    finally:
        st = g.w.last('/controller/status')
        cycles = st.cycle_count if st else None
        rcs = g.stop()
    growth = {n: (last[n] - base[n]) / base[n] for n in base}
    seqs, stamps = [], []
    for m in open_bag(g.bag_path()).messages(['/winch/command']):
        c = deserialize_message(m.data, WinchCommand)
        seqs.append(c.sequence)
        stamps.append(c.header.stamp.sec + c.header.stamp.nanosec * 1e-9)
    gaps = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
    missed = sum(1 for d in gaps if d > 1.5 * CONTROL_PERIOD_S)
    expected = seqs[-1] - seqs[0] + 1 if seqs else 0
    record('soak AUTO', duration_s=SOAK_S, ran_s=round(time.monotonic() - t0, 1),
           ended_early=str(ended)[:300] if ended else None, driver_params=DRIVER_PARAMS, cycles=cycles,
           rss_start_kb=base, rss_end_kb=last,
           rss_growth_pct={n: round(100 * v, 2) for n, v in growth.items()},
           commands=len(seqs), commands_expected=expected, unplanned_faults=faults, missed_deadlines=missed,
           missed_pct=round(100.0 * missed / max(1, len(gaps)), 4),
           max_interval_ms=round(1e3 * max(gaps, default=0.0), 1),
           control_rate_hz=rate, recorder_rc=rcs.get('recorder'))
    assert rcs['recorder'] == 0
    assert ended is None, ended
    assert not faults, faults
    assert len(seqs) == expected == len(set(seqs)), (len(seqs), expected)
    assert missed / max(1, len(gaps)) < 0.001, (missed, len(gaps))
    assert all(v < 0.05 for v in growth.values()), growth
