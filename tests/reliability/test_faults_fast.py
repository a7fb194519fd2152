"""The most important faults against the whole simulated graph (real processes over DDS and UDP).
Each test measures the reaction time and checks: motors neutral (or the documented safe mode), the
glider never driven into the ground, the cause on /diagnostics and in the bag."""
import time

import pytest
from rel_bag import diag_mentions, read_bag
from rel_graph import Graph
from rel_results import record, within

pytestmark = pytest.mark.integration


@pytest.fixture
def graph(tmp_path):
    # None of these faults is a late estimate, so a test machine's scheduling hiccup must not pass for
    # one: the controller gets 1.5 s of staleness instead of the field's 0.5 s (the estimator-kill case,
    # which measures that timeout, runs with the default in the soak part).
    g = Graph(str(tmp_path), controller_args=['-p', 'reactions.estimate_timeout_s:=1.5']).start()
    try:
        yield g
    finally:
        g.stop()


def hold_and_check_flight(g, since: float, sim_s: float = 5.0) -> float:
    """Let `sim_s` of simulated time pass; the glider must not have crashed. Returns the lowest altitude."""
    t_sim_end = g.truth().sim_time_s + sim_s
    assert g.w.wait_for_message('/sim/truth', sim_s * 4 + 10, where=lambda m: m.sim_time_s > t_sim_end)
    assert not g.crashed_since(since), g.min_altitude_since(since)
    return g.min_altitude_since(since)


def finish_and_read_bag(g):
    rcs = g.stop()
    counts, diags, truncated = read_bag(g.bag_path())
    assert rcs['recorder'] == 0 and not truncated, rcs
    return counts, diags


def test_controller_sigkill_during_reel_out_goes_neutral(graph):
    from kite_interfaces.msg import ControllerStatus as CS
    g = graph
    g.wait_cycling(phase=CS.PHASE_REEL_OUT)
    wall = time.time()
    t_kill = g.kill('controller')
    t_neutral = g.wait_neutral(t_kill, 5.0)
    assert t_neutral is not None, g.logs()
    assert g.wait_diag('winch_driver', 'stale', wall, 10.0) is not None, g.logs()
    min_alt = hold_and_check_flight(g, t_kill)
    counts, diags = finish_and_read_bag(g)
    assert diag_mentions(diags, 'winch_driver', 'stale'), diags[-5:]
    record('controller SIGKILL in reel-out', reaction='driver watchdog COMMAND_STALE, both pulses 1500 us',
           reaction_ms=round(within('controller SIGKILL -> neutral', (t_neutral - t_kill) * 1e3), 1),
           min_altitude_m=round(min_alt, 1),
           bag_messages=sum(counts.values()), bag_diagnostics=counts['/diagnostics'])


@pytest.mark.parametrize('phase', ['reel_out'])
def test_link_loss_holds_retrieve_law(graph, phase):
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.srv import SimFault
    g = graph
    g.wait_cycling(phase=CS.PHASE_REEL_OUT if phase == 'reel_out' else CS.PHASE_REEL_IN)
    wall = time.time()
    t0 = time.monotonic()
    assert g.fault(SimFault.Request.FAULT_LINK_LOSS).success
    st = g.w.wait_for_message('/controller/status', 15.0, where=lambda m: m.mode == CS.MODE_FAULT)
    assert st is not None, g.logs()
    t_fault = time.monotonic()
    assert st.limit_flags & CS.LIMIT_LINK_LOST, (st.limit_flags, st.last_transition_reason)
    assert g.wait_diag('controller', 'link', wall, 10.0) is not None, g.logs()
    min_alt = hold_and_check_flight(g, t0, 10.0)
    tr = g.truth()
    assert tr.tension_n > 0.0 and not g.crashed_since(t0)
    counts, diags = finish_and_read_bag(g)
    assert diag_mentions(diags, 'controller', 'link'), diags[-5:]
    record(f'autopilot link lost in {phase.replace("_", "-")}', reaction='controller FAULT, LIMIT_LINK_LOST, '
           'retrieve law held', reaction_ms=round(within('link lost -> FAULT', (t_fault - t0) * 1e3), 1),
           min_altitude_m=round(min_alt, 1),
           tension_after_10s_n=round(tr.tension_n, 1), bag_messages=sum(counts.values()))


def test_battery_sag_below_undervoltage_trips_neutral(graph):
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import WinchSensors as WS
    from kite_interfaces.srv import SimFault
    g = graph
    g.wait_cycling()
    wall = time.time()
    t0 = time.monotonic()
    # 25.4 V -> 15.4 V open-circuit: below the 18 V limit even while a reel-out charges it (+~2 V at 15 A)
    assert g.fault(SimFault.Request.FAULT_BATTERY_SAG, value=10.0).success
    t_neutral = g.wait_neutral(t0, 20.0)
    assert t_neutral is not None, g.logs()
    ws = g.w.wait_for_message('/winch/sensors', 10.0, where=lambda m: m.fault_flags & WS.FAULT_UNDERVOLTAGE)
    assert ws is not None, g.logs()
    st = g.w.wait_for_message('/controller/status', 10.0, where=lambda m: m.mode == CS.MODE_FAULT)
    assert st is not None and st.limit_flags & CS.LIMIT_DRIVER_FAULT, g.logs()
    assert g.wait_diag('winch_driver', 'UNDERVOLTAGE', wall, 10.0) is not None
    min_alt = hold_and_check_flight(g, t0)
    # re-arm refused while the cause is present
    assert not g.estop(rearm=True).success
    counts, diags = finish_and_read_bag(g)
    assert diag_mentions(diags, 'winch_driver', 'UNDERVOLTAGE')
    record('battery sag 10 V (below the 18 V limit)', reaction='driver UNDERVOLTAGE after its 2 s hold, neutral; '
           'controller FAULT (driver fault); re-arm refused while low',
           reaction_ms=round(within('battery sag -> neutral', (t_neutral - t0) * 1e3), 1),
           min_altitude_m=round(min_alt, 1), bag_messages=sum(counts.values()))
