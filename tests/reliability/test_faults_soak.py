"""The rest of the fault catalogue against the whole simulated graph (make soak): each test measures its
reaction time and checks the safe end state, the glider not driven into the ground, the cause on
/diagnostics and in the bag. (Device detach: tests/driver/test_phidget_backend.py
::test_detach_while_active_drives_neutral_and_raises_the_fault, against the phidget fake.)"""
import os
import subprocess
import sys
import time

import pytest
from rel_bag import diag_mentions, read_bag
from rel_graph import Graph
from rel_results import record, within
from test_faults_fast import finish_and_read_bag, hold_and_check_flight

pytestmark = [pytest.mark.integration, pytest.mark.soak]


@pytest.fixture
def graph(tmp_path):
    g = Graph(str(tmp_path)).start()
    try:
        yield g
    finally:
        g.stop()


def _mode(g, mode, since, timeout_s=20.0):
    found = []

    def pred():
        with g.w._lock:
            for m, t in zip(g.w.messages['/controller/status'], g.w.arrivals['/controller/status'], strict=True):
                if t >= since and m.mode == mode:
                    found.append((m, t))
                    return True
        return False
    return found[0] if g.w.wait_for(pred, timeout_s) else (None, None)


@pytest.mark.parametrize('victim,limit,text', [('estimator', 'LIMIT_STALE_ESTIMATE', 'old'),
                                               ('mavlink_bridge', 'LIMIT_LINK_LOST', 'link')])
def test_killed_node_makes_the_controller_fault(graph, victim, limit, text):
    from kite_interfaces.msg import ControllerStatus as CS
    g = graph
    g.wait_cycling()
    wall = time.time()
    t_kill = g.kill(victim)
    st, t_fault = _mode(g, CS.MODE_FAULT, t_kill, 20.0)
    assert st is not None, g.logs()
    assert st.limit_flags & getattr(CS, limit), (st.limit_flags, st.last_transition_reason)
    assert g.wait_diag('controller', text, wall, 10.0) is not None
    t_neutral = g.wait_neutral(t_kill, 15.0) if victim == 'estimator' else None
    if victim == 'estimator':
        assert t_neutral is not None, g.logs()      # ramp to zero over 1.5 s, then 0 V = 1500 us
    min_alt = hold_and_check_flight(g, t_kill, 10.0)
    counts, diags = finish_and_read_bag(g)
    assert diag_mentions(diags, 'controller', text)
    record(f'{victim} SIGKILL', reaction=f'controller FAULT ({st.last_transition_reason})',
           reaction_ms=round(within(f'{victim} SIGKILL -> FAULT', (t_fault - t_kill) * 1e3), 1),
           neutral_ms=round(within('estimator SIGKILL -> neutral', (t_neutral - t_kill) * 1e3), 1)
           if t_neutral else None,
           min_altitude_m=round(min_alt, 1), bag_messages=sum(counts.values()))


def test_link_loss_during_reel_in(graph):
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.srv import SimFault
    g = graph
    g.wait_cycling(300.0, phase=CS.PHASE_REEL_IN, settle_s=0.5)
    t0 = time.monotonic()
    assert g.fault(SimFault.Request.FAULT_LINK_LOSS).success
    st, t_fault = _mode(g, CS.MODE_FAULT, t0, 20.0)
    assert st is not None and st.limit_flags & CS.LIMIT_LINK_LOST, g.logs()
    min_alt = hold_and_check_flight(g, t0, 10.0)
    counts, diags = finish_and_read_bag(g)
    assert diag_mentions(diags, 'controller', 'link')
    record('autopilot link lost in reel-in', reaction='controller FAULT, LIMIT_LINK_LOST, retrieve law held',
           reaction_ms=round(within('link lost -> FAULT', (t_fault - t0) * 1e3), 1), min_altitude_m=round(min_alt, 1),
           bag_messages=sum(counts.values()))


# name, SimFault bit, value, how long to watch (s of wall time), who reacts, what /diagnostics must say
INJECTED = [
    ('encoder dropout', 'FAULT_ENCODER_DROPOUT', 0.0, 15.0, 'winch_driver', 'encoder'),
    # a frozen reading is only told from a steady one once the drive moves: the next phase turn at the latest
    ('stuck main current sensor', 'FAULT_STUCK_MAIN_CURRENT', 0.0, 90.0, 'winch_driver', 'stuck'),
    # cable_break_time_s (15 s) is longer than any normal slack at a phase turn (docs/controller.md)
    ('cable break', 'FAULT_CABLE_BREAK', 0.0, 30.0, 'controller', 'cable break'),
    ('glider stall', 'FAULT_STALL', 0.0, 20.0, None, None),
]


@pytest.mark.parametrize('name,bit_name,value,watch_s,reactor,text', INJECTED)
def test_injected_fault(graph, name, bit_name, value, watch_s, reactor, text):
    """Record what the graph does after the fault; it must not drive the glider into the ground, and each
    detected fault ends neutral or in FAULT with its cause on /diagnostics and in the bag. The true current
    is recorded, not bounded: once neutral, the Sabertooth brakes and a pulling glider sets the current."""
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import WinchSensors
    from kite_interfaces.srv import SimFault
    g = graph
    g.wait_cycling(phase=CS.PHASE_REEL_OUT)
    t0, t0_wall = time.monotonic(), time.time()
    assert g.fault(getattr(SimFault.Request, bit_name), value=value).success
    t_neutral = g.wait_neutral(t0, watch_s)
    st, t_fault = _mode(g, CS.MODE_FAULT, t0, 1.0)
    min_alt = hold_and_check_flight(g, t0, watch_s) if bit_name != 'FAULT_CABLE_BREAK' else float('nan')
    truths = g.truth_since(t0)
    peak = max(abs(m.main_current_a) for m in truths)
    t_peak29 = next((m for m in truths if abs(m.main_current_a) > 29.0), None)
    st_now = g.w.last('/controller/status')
    ws = g.w.last('/winch/sensors')
    diag = g.wait_diag(reactor, text, t0_wall, 5.0) if reactor else None
    counts, diags = finish_and_read_bag(g)
    record(name, reaction=f'controller {st_now.mode_name} ({st_now.last_transition_reason}); driver faults '
           f'0x{ws.fault_flags:x}', neutral_ms=round((t_neutral - t0) * 1e3, 1) if t_neutral else None,
           fault_ms=round((t_fault - t0) * 1e3, 1) if t_fault else None, min_altitude_m=round(min_alt, 1),
           peak_main_current_a=round(peak, 1), over_29a=t_peak29 is not None,
           cable_m=round(truths[-1].cable_length_m, 1),
           diagnostics=bool(diag), in_bag=diag_mentions(diags, reactor, text) if reactor else None,
           bag_messages=sum(counts.values()))
    assert truths[-1].cable_length_m > 1.0
    if reactor is None:      # the stall: a documented reaction, not necessarily a fault (docs/controller.md)
        return
    assert t_neutral is not None or st_now.mode == CS.MODE_FAULT, st_now.last_transition_reason
    assert diag is not None, f'{reactor} never said {text!r} on /diagnostics:\n{g.logs()}'
    assert diag_mentions(diags, reactor, text), f'{text!r} not in the bag'
    if reactor == 'winch_driver':
        assert ws.fault_flags & (WinchSensors.FAULT_SENSOR_RANGE | WinchSensors.FAULT_ENCODER_STALE)


def test_recorder_killed_loses_at_most_the_last_second(graph):
    from rclpy.serialization import deserialize_message

    from kite_control.bag.mcap_reader import open_bag
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import WinchCommand
    g = graph
    seen = []
    g.w.node.create_subscription(WinchCommand, '/winch/command',
                                 lambda m: seen.append((time.monotonic(), m.sequence)), 1000)
    g.wait_cycling()
    g.w.wait_for(lambda: len(seen) > 200, 30.0)
    t_kill = g.kill('recorder')
    assert g.w.last('/controller/status').mode == CS.MODE_AUTO      # the graph does not care
    recorded = set()
    bag = open_bag(g.bag_path())
    for m in bag.messages(['/winch/command']):
        recorded.add(deserialize_message(m.data, WinchCommand).sequence)
    # the first commands go before the recorder has discovered /winch/command: count from its first one
    first = min(recorded)
    old = {s for t, s in seen if t < t_kill - 1.0 and s >= first}
    lost = old - recorded
    rec = subprocess.run([sys.executable, '-m', 'kite_control.bag.recover', g.bag_path()],
                         capture_output=True, text=True,
                         timeout=120)
    counts, _diags, truncated = read_bag(g.bag_path())
    record('recorder SIGKILL', reaction='graph stays in AUTO; bag cut short, recovered',
           not_recorded_before_discovery=first - 1, commands_before_kill_minus_1s=len(old), lost=len(lost),
           recorded_commands=len(recorded),
           truncated_before_recover=bag.truncated, recover_rc=rec.returncode,
           after_recover_messages=sum(counts.values()))
    assert bag.truncated and not lost, (len(lost), sorted(lost)[:10])
    assert rec.returncode == 0 and not truncated, rec.stdout + rec.stderr


def test_recorder_disk_full(tmp_path):
    from kite_interfaces.msg import ControllerStatus as CS
    if os.geteuid() != 0:
        pytest.skip('needs root to mount a 1 MB tmpfs')
    mnt = tmp_path / 'tiny'
    mnt.mkdir()
    subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=1m', 'tmpfs', str(mnt)], check=True, timeout=20)
    g = None
    try:
        g = Graph(str(mnt)).start()
        g.wait_cycling()
        wall = time.time()
        t0 = time.monotonic()
        d = g.wait_diag('recorder', '', wall - 600, 240.0, min_level=2)
        assert d is not None, g.logs()
        t_err = time.monotonic()
        text = [s.message for s in d.status if 'recorder' in s.name][0]
        assert g.procs['recorder'].alive()
        assert g.w.last('/controller/status').mode == CS.MODE_AUTO, g.w.last('/controller/status')
        record('recorder disk full (1 MB tmpfs)', reaction=f'recorder ERROR on /diagnostics: {text}; node alive; '
               'graph in AUTO', reaction_s=round(t_err - t0, 1))
    finally:
        if g:
            g.stop()
        subprocess.run(['umount', str(mnt)], timeout=20)


def _since(g, topic, since, where, timeout_s):
    """The first message on `topic` that arrived after `since` and satisfies `where`: (msg, arrival) or (None, None)."""
    found = []

    def pred():
        with g.w._lock:
            for m, t in zip(g.w.messages[topic], g.w.arrivals[topic], strict=True):
                if t >= since and where(m):
                    found.append((m, t))
                    return True
        return False
    return found[0] if g.w.wait_for(pred, timeout_s) else (None, None)


def test_simulator_restarted(graph):
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import WinchSensors as WS
    g = graph
    g.wait_cycling()
    t_kill = g.kill('sim')
    ws, t_det = _since(g, '/winch/sensors', t_kill, lambda m: m.fault_flags & WS.FAULT_DEVICE_DETACHED, 10.0)
    assert ws is not None, g.logs()
    neutral_at = g.wait_neutral(t_kill, 1.0)     # the sim is dead: its last truth; the driver's own pulses:
    st, t_fault = _mode(g, CS.MODE_FAULT, t_kill, 20.0)
    assert st is not None, g.logs()
    assert ws.main_pulse_us == 1500.0 and ws.storage_pulse_us == 1500.0
    g.start_one('sim')
    t_restart = time.monotonic()
    assert _since(g, '/sim/truth', t_restart, lambda m: True, 60.0)[0] is not None, g.logs()
    # DEVICE_DETACHED stays latched until the operator's e-stop rearm, which the driver refuses until it reads again

    def operator_rearms():
        if not g.estop(rearm=True).success:
            return False
        g.set_mode(CS.MODE_STOP)
        return g.set_mode(CS.MODE_AUTO).accepted and \
            _since(g, '/controller/status', time.monotonic(), lambda m: m.mode == CS.MODE_AUTO, 5.0)[0] is not None
    assert g.w.wait_for(operator_rearms, 90.0), g.logs()
    g.wait_cycling(120.0)
    t_back = time.monotonic()
    counts, diags = finish_and_read_bag(g)
    assert diag_mentions(diags, 'winch_driver', 'analog')
    record('simulator SIGKILL and restart', reaction='driver DEVICE_DETACHED (no analog reading 0.5 s), pulses '
           '1500 us, controller FAULT; after restart: rearm, STOP, AUTO',
           detached_ms=round(within('simulator SIGKILL -> DEVICE_DETACHED', (t_det - t_kill) * 1e3), 1),
           fault_ms=round((t_fault - t_kill) * 1e3, 1),
           restart_to_cycling_s=round(t_back - t_restart, 1), bag_messages=sum(counts.values()),
           last_truth_neutral=neutral_at is not None)
