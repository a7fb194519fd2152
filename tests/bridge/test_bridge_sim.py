"""The issue's acceptance: the real bridge against kite_sim's MP2028 emulator, both real processes over UDP."""
import bisect
import math
import threading
import time

import pytest
from autopilot import free_udp_port

from kite_common.qos import LATCHED, STREAM
from kite_interfaces.msg import GliderState, LinkStatus, PitchSetpoint, SimTruth
from kite_interfaces.srv import ReleaseCable, SimFault

from helpers.procs import start_node
from helpers.ros import Watcher
from helpers.sim import release_held_flight

pytestmark = pytest.mark.integration
TELEMETRY_PERIOD_S = 0.2   # the MP2028's 5 Hz (the sim's default)
HEARTBEAT_TIMEOUT_S = 3.0  # the bridge's default
EVENT_RELEASED = SimTruth.EVENT_RELEASED


@pytest.fixture(scope='module')
def rig():
    port = free_udp_port()
    bridge = start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}')
    sim = start_node('kite_sim', 'sim', '-p', f'mavlink_url:=udpout:127.0.0.1:{port}', '-p', 'start_airborne:=true')
    w = Watcher('bridge_sim_watcher')
    w.subscribe(GliderState, '/glider/state', STREAM)
    w.subscribe(SimTruth, '/sim/truth', STREAM)
    w.subscribe(LinkStatus, '/glider/link', LATCHED)
    try:
        ok = w.wait_for_message('/glider/link', 60, lambda m: m.connected)
        assert ok is not None, sim.output()[-2000:] + bridge.output()[-2000:]
        yield w, sim, bridge
    finally:
        w.close()
        rc_b, rc_s = bridge.stop(), sim.stop()
        print(bridge.output()[-2000:])
        assert rc_b == 0 and rc_s == 0


def snapshot(w, topic):
    with w._lock:
        return list(w.arrivals[topic]), list(w.messages[topic])


def within_range_in_window(times, msgs, t, value_of, target, before_s, after_s):
    """Distance of target from [min, max] of value_of(truth) over the truth published in the window."""
    lo, hi = bisect.bisect_left(times, t - before_s), bisect.bisect_right(times, t + after_s)
    values = [value_of(m) for m in msgs[lo:hi]]
    if not values:
        return math.inf
    return max(0.0, min(values) - target, target - max(values))


def closest_in_window(times, msgs, t, value_of, target, before_s, after_s):
    """Smallest |value_of(truth) - target| over the truth published within [t - before_s, t + after_s]."""
    lo, hi = bisect.bisect_left(times, t - before_s), bisect.bisect_right(times, t + after_s)
    return min((abs(value_of(m) - target) for m in msgs[lo:hi]), default=math.inf)


def test_attitude_and_position_match_the_truth_within_one_telemetry_period(rig):
    w, _, _ = rig
    # compare from one second after the truth stream reached us: before that, truth samples are still
    # missing at the watcher (discovery) and the launch transient moves the airspeed by ~1 m/s^2
    first_truth = w.count('/sim/truth')
    assert w.wait_for(lambda: w.count('/sim/truth') >= first_truth + 50, 30)
    n0 = w.count('/glider/state')
    assert w.wait_for(lambda: w.count('/glider/state') >= n0 + 40, 30)  # 10 telemetry periods x 4 messages
    t_truth, truth = snapshot(w, '/sim/truth')
    t_state, states = snapshot(w, '/glider/state')
    checked = 0
    # the state published at t carries what the sim sent at most one period (plus transport) before
    window = dict(before_s=TELEMETRY_PERIOD_S + 0.05, after_s=0.05)
    for t, st in list(zip(t_state, states, strict=True))[n0:]:
        if math.isnan(st.pitch_rad) or math.isnan(st.relative_altitude_m):
            continue
        assert closest_in_window(t_truth, truth, t, lambda m: m.pitch_rad, st.pitch_rad, **window) < 2e-3
        assert closest_in_window(t_truth, truth, t, lambda m: m.roll_rad, st.roll_rad, **window) < 2e-3
        yaw_err = closest_in_window(t_truth, truth, t, lambda m, y=st.yaw_rad: math.cos(m.yaw_rad - y), 1.0,
                                    **window)
        assert yaw_err < 1e-5
        assert closest_in_window(t_truth, truth, t, lambda m: -m.glider_position_m.z, st.relative_altitude_m,
                                 **window) < 0.05
        # airspeed moves between two 20 ms truth samples more than a pose does, and the emulator reads the
        # plant between them: the telemetry must lie within the truth's range over the window
        assert within_range_in_window(t_truth, truth, t, lambda m: m.airspeed_mps, st.airspeed_mps, **window) < 0.05
        checked += 1
    assert checked >= 20


def test_a_setpoint_moves_the_sim_glider_pitch(rig):
    w, _, _ = rig
    release_held_flight(w)   # the held airborne start ignores the pitch until the first drive pulse
    start = w.last('/sim/truth')
    target = start.pitch_setpoint_rad + math.radians(8)
    pub = w.node.create_publisher(PitchSetpoint, '/glider/pitch_setpoint', STREAM)
    stop = threading.Event()

    def controller():
        while not stop.is_set():
            pub.publish(PitchSetpoint(pitch_rad=target, spoiler=0.3))
            stop.wait(0.1)
    t = threading.Thread(target=controller)
    t.start()
    try:
        held = w.wait_for_message('/sim/truth', 10, lambda m: abs(m.pitch_setpoint_rad - target) < 1e-4)
        assert held is not None, w.last('/sim/truth').pitch_setpoint_rad
        moved = w.wait_for_message('/sim/truth', 20, lambda m: m.pitch_rad - start.pitch_rad
                                   > 0.5 * (target - start.pitch_rad))
        assert moved is not None, (start.pitch_rad, w.last('/sim/truth').pitch_rad, target)
        st = w.wait_for_message('/glider/state', 5, lambda s: abs(s.pitch_setpoint_rad - target) < 1e-9)
        assert st is not None
        # the spoiler rides along (DO_SET_ACTUATOR, float32 on the wire), and the autopilot retracts it
        # once the commands stop
        assert w.wait_for_message('/sim/truth', 10, lambda m: abs(m.spoiler - 0.3) < 1e-6) is not None
        stop.set()
        assert w.wait_for_message('/sim/truth', 15, lambda m: m.spoiler == 0.0) is not None
    finally:
        stop.set()
        t.join()
        w.node.destroy_publisher(pub)


def test_release_is_acknowledged_and_the_tether_released(rig):
    w, _, _ = rig
    assert not w.last('/sim/truth').events & EVENT_RELEASED
    r = w.call(ReleaseCable, '/mavlink_bridge/release_cable', ReleaseCable.Request(origin='acceptance test'), 10)
    assert r.success and r.mav_result == 0 and r.attempts >= 1, r.message
    assert w.wait_for_message('/sim/truth', 10, lambda m: m.events & EVENT_RELEASED) is not None


def test_link_loss_when_the_sim_stops_talking(rig):
    w, _, _ = rig
    n0 = w.count('/glider/link')
    t_inject = time.monotonic()
    r = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_LINK_LOSS, active=True),
               10)
    assert r.success, r.message

    def first_down():
        times, msgs = snapshot(w, '/glider/link')
        return next((t for t, m in zip(times[n0:], msgs[n0:], strict=True) if not m.connected), None)
    assert w.wait_for(lambda: first_down() is not None, HEARTBEAT_TIMEOUT_S + 5)
    t_down = first_down()
    # the last heartbeat left at most one heartbeat period before the fault: loss within the timeout + 0.5 s
    print(f'link loss reported {t_down - t_inject:.3f} s after the sim stopped')
    assert t_down - t_inject <= HEARTBEAT_TIMEOUT_S + 0.5
    assert w.wait_for_message('/glider/state', 5, lambda s: not s.link_ok) is not None
    w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_LINK_LOSS, active=False), 10)
    assert w.wait_for(lambda: w.last('/glider/link').connected, 10)
