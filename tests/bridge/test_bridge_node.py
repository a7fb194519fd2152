"""The real mavlink_bridge process against a pymavlink autopilot in the test process, over loopback UDP."""
import math
import threading
import time
from itertools import pairwise

import pytest
from autopilot import FakeAutopilot, free_udp_port
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import Imu, NavSatFix

from kite_common.qos import LATCHED, STREAM
from kite_control.mavlink import mavlink
from kite_control.mavlink.telemetry import euler_from_quat
from kite_interfaces.msg import GliderState, LinkStatus, PitchSetpoint, WinchState
from kite_interfaces.srv import ReleaseCable

from helpers.procs import start_node, wait_for
from helpers.ros import Watcher

pytestmark = pytest.mark.integration
HEARTBEAT_TIMEOUT_S = 2.0


@pytest.fixture(scope='module')
def rig():
    port = free_udp_port()
    node = start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}',
                      '-p', f'heartbeat_timeout_s:={HEARTBEAT_TIMEOUT_S}', '-p', 'release_timeout_s:=0.3',
                      '-p', 'release_retries:=2', '-p', 'release_servo:=7')
    w = Watcher('bridge_test_watcher')
    for t, topic in ((Imu, '/glider/imu'), (NavSatFix, '/glider/fix'), (GliderState, '/glider/state')):
        w.subscribe(t, topic, STREAM)
    w.subscribe(LinkStatus, '/glider/link', LATCHED)
    w.subscribe(DiagnosticArray, '/diagnostics')
    ap = None
    try:
        assert w.wait_for_node('mavlink_bridge', 30), node.output()
        assert w.wait_for_message('/glider/link', 30) is not None, node.output()  # the socket is bound
        ap = FakeAutopilot(port)
        yield node, w, ap
    finally:
        if ap:
            ap.close()
        w.close()
        rc = node.stop()
        print(node.output()[-3000:])
        assert rc == 0


def test_telemetry_reaches_the_ros_topics(rig):
    node, w, ap = rig
    assert w.wait_for_message('/glider/link', 15, lambda m: m.connected) is not None, node.output()
    st = w.wait_for_message('/glider/state', 15, lambda m: m.link_ok and not math.isnan(m.battery_voltage_v)
                            and not math.isnan(m.latitude_deg) and not math.isnan(m.airspeed_mps))
    assert st is not None, node.output()
    # every field moves with the step counter k; find k from the pitch and check the rest against it
    k_candidates = [k for k in range(ap.k) if abs(ap.values(k)['pitch'] - st.pitch_rad) < 1e-6]
    assert k_candidates
    assert any(abs(ap.values(k)['yaw'] - st.yaw_rad) < 1e-6 for k in k_candidates)
    assert st.battery_voltage_v == pytest.approx(11.8)
    assert st.airspeed_mps == pytest.approx(21.0) and st.climb_rate_mps == pytest.approx(0.15)
    assert (st.velocity_north_mps, st.velocity_east_mps, st.velocity_down_mps) == pytest.approx((1.2, -0.8, -0.15))
    imu = w.last('/glider/imu')
    roll, pitch, yaw = euler_from_quat((imu.orientation.x, imu.orientation.y, imu.orientation.z, imu.orientation.w))
    ks = [k for k in range(ap.k) if abs(ap.values(k)['pitch'] + pitch) < 1e-5]  # ENU/FLU: pitch flips
    assert ks and any(abs(math.pi / 2 - ap.values(k)['yaw'] - yaw) < 1e-5 for k in ks)
    assert imu.header.frame_id == 'glider' and imu.linear_acceleration_covariance[0] == -1.0
    fix = w.last('/glider/fix')
    assert any(abs(ap.values(k)['lat'] - fix.latitude) < 2e-7 and abs(ap.values(k)['lon'] - fix.longitude) < 2e-7
               for k in range(ap.k))
    # rates: one ROS message per telemetry message (10 Hz from the peer)
    n0, t0 = w.count('/glider/imu'), time.monotonic()
    assert w.wait_for(lambda: w.count('/glider/imu') >= n0 + 10, 10)
    assert (w.count('/glider/imu') - n0) / (time.monotonic() - t0) > 5.0


def test_setpoint_streams_at_5hz_or_more_and_stops_when_the_controller_does(rig):
    node, w, ap = rig
    pub = w.node.create_publisher(PitchSetpoint, '/glider/pitch_setpoint', STREAM)
    stop = threading.Event()

    def controller():  # 5 Hz, the slowest the contract allows
        while not stop.is_set():
            pub.publish(PitchSetpoint(pitch_rad=math.radians(20)))
            stop.wait(0.2)
    t = threading.Thread(target=controller)
    t.start()
    try:
        assert wait_for(lambda: len(ap.messages('SET_ATTITUDE_TARGET')) >= 5, 15), node.output()
        n0, t0 = len(ap.messages('SET_ATTITUDE_TARGET')), time.monotonic()
        assert wait_for(lambda: time.monotonic() - t0 >= 2.0, 5)
        rate = (len(ap.messages('SET_ATTITUDE_TARGET')) - n0) / (time.monotonic() - t0)
    finally:
        stop.set()
        t.join()
    assert rate >= 5.0, rate
    _, m = ap.messages('SET_ATTITUDE_TARGET')[-1]
    assert m.type_mask == 71 and (m.target_system, m.target_component) == (1, 1)
    q = m.q
    roll, pitch, _ = euler_from_quat((q[1], q[2], q[3], q[0]))
    assert pitch == pytest.approx(math.radians(20), abs=1e-5) and roll == pytest.approx(0.0, abs=1e-6)
    st = w.wait_for_message('/glider/state', 5, lambda s: abs(s.pitch_setpoint_rad - math.radians(20)) < 1e-9)
    assert st is not None
    stopped_at = time.monotonic()
    # the stream ends within ~1 s of the last set-point: nothing arrives for a second after that
    assert wait_for(lambda: (time.monotonic() - ap.messages('SET_ATTITUDE_TARGET')[-1][0]) > 1.0, 10)
    assert ap.messages('SET_ATTITUDE_TARGET')[-1][0] - stopped_at < 1.5
    w.node.destroy_publisher(pub)


def test_winch_status_goes_to_the_autopilot_link_at_2hz(rig):
    node, w, ap = rig
    pub = w.node.create_publisher(WinchState, '/winch/state', STREAM)
    n0 = len(ap.messages('WINCH_STATUS'))
    t0 = time.monotonic()
    msg = WinchState(cable_length_m=123.0, cable_speed_mps=2.5, tension_n=98.0665, battery_voltage_v=24.5,
                     main_current_a=-9.0, valid=True)

    def got():
        pub.publish(msg)
        return len(ap.messages('WINCH_STATUS')) >= n0 + 7
    assert wait_for(got, 20, poll_s=0.05)
    times = [t for t, _ in ap.messages('WINCH_STATUS')[n0:]]
    gaps = sorted(b - a for a, b in pairwise(times))  # from the first one: discovery time does not count
    # the median gap: the rate the bridge keeps, whatever one late wake-up of a process on a busy machine adds
    assert 1 / 3.0 < gaps[len(gaps) // 2] < 1 / 1.5, gaps
    assert times[0] - t0 < 10
    _, m = ap.messages('WINCH_STATUS')[-1]
    assert m.tension == pytest.approx(10.0, rel=1e-5) and m.line_length == pytest.approx(123.0)
    assert m.speed == pytest.approx(2.5) and m.current == pytest.approx(-9.0) and m.voltage == pytest.approx(24.5)
    w.node.destroy_publisher(pub)


def test_release_is_acknowledged(rig):
    node, w, ap = rig
    ap.ack_result = mavlink.MAV_RESULT_ACCEPTED
    r = w.call(ReleaseCable, '/mavlink_bridge/release_cable', ReleaseCable.Request(origin='test'), 10)
    assert r.success and r.mav_result == 0 and r.attempts == 1, r.message
    _, cmd = ap.messages('COMMAND_LONG')[-1]
    assert cmd.command == mavlink.MAV_CMD_DO_SET_SERVO and cmd.param1 == 7 and cmd.param2 == 1900


def test_release_without_ack_fails_clearly_and_keeps_streaming(rig):
    node, w, ap = rig
    ap.ack_result = None
    n0 = len(ap.messages('COMMAND_LONG'))
    try:
        r = w.call(ReleaseCable, '/mavlink_bridge/release_cable',
                   ReleaseCable.Request(servo=3, pulse_us=1100, origin='test'), 10)
    finally:
        ap.ack_result = mavlink.MAV_RESULT_ACCEPTED
    assert not r.success and r.mav_result == 255 and r.attempts == 3
    assert r.message.startswith('no ack after 3 attempts'), r.message
    cmds = [m for _, m in ap.messages('COMMAND_LONG')[n0:]]
    assert [(c.param1, c.param2, c.confirmation) for c in cmds] == [(3, 1100, 0), (3, 1100, 1), (3, 1100, 2)]


def test_garbage_is_counted_and_telemetry_keeps_flowing(rig):
    node, w, ap = rig
    before = w.last('/glider/link')
    wire = mavlink.MAVLink(None, 1, 1)
    good = bytearray(wire.attitude_encode(1, 0, 0, 0, 0, 0, 0).pack(wire))
    good[-2] ^= 0x55  # bad CRC
    for _ in range(100):
        ap.send_raw(bytes(good))
        ap.send_raw(b'\xfd\x09\x00\x00\x00\x01\x01')  # truncated
        ap.send_raw(bytes(range(256)))  # stray bytes
        time.sleep(0.005)  # pacing, not synchronisation: a UDP burst beyond the socket buffer is dropped
    n0 = w.count('/glider/imu')
    link = w.wait_for_message('/glider/link', 10, lambda m: m.bad_crc >= before.bad_crc + 90
                              and m.bad_frames >= before.bad_frames + 180)
    assert link is not None, w.last('/glider/link')
    assert w.wait_for(lambda: w.count('/glider/imu') > n0 + 5, 10)
    assert node.alive()


def test_link_loss_is_reported_within_the_timeout(rig):
    node, w, ap = rig
    assert w.wait_for_message('/glider/link', 10, lambda m: m.connected) is not None
    ap.heartbeat_on = False  # the autopilot goes silent (telemetry too)
    ap.telemetry_on = False
    wait_for(lambda: ap.last_heartbeat_sent is not None, 1)
    last_hb = ap.last_heartbeat_sent
    n0 = w.count('/glider/link')

    def first_down():
        with w._lock:
            pairs = list(zip(w.arrivals['/glider/link'], w.messages['/glider/link'], strict=True))[n0:]
        return next((t for t, m in pairs if not m.connected), None)
    assert w.wait_for(lambda: first_down() is not None, HEARTBEAT_TIMEOUT_S + 5)
    delay = first_down() - last_hb
    print(f'link loss reported {delay:.3f} s after the last heartbeat (timeout {HEARTBEAT_TIMEOUT_S} s)')
    assert HEARTBEAT_TIMEOUT_S - 0.1 <= delay <= HEARTBEAT_TIMEOUT_S + 0.5
    assert w.wait_for_message('/glider/state', 5, lambda s: not s.link_ok) is not None
    ap.heartbeat_on = ap.telemetry_on = True
    t_back = time.monotonic()
    assert w.wait_for(lambda: w.last('/glider/link').connected, 10)
    print(f'link back {time.monotonic() - t_back:.3f} s after heartbeats resumed')


def test_diagnostics_carry_the_link_and_the_counters(rig):
    node, w, ap = rig

    def ours(m):
        return any(s.name.endswith('mavlink_bridge') and s.level == DiagnosticStatus.OK for s in m.status)
    d = w.wait_for_message('/diagnostics', 10, ours)
    assert d is not None
    values = {kv.key: kv.value for s in d.status if s.name.endswith('mavlink_bridge') for kv in s.values}
    for key in ('connected', 'bad_crc', 'bad_frames', 'unknown_ids', 'messages_received', 'setpoints_sent'):
        assert key in values
    assert values['connected'] == 'True' and int(values['messages_received']) > 0


def test_bad_parameters_are_refused_with_a_reason_and_the_node_runs(rig):
    _, w, _ = rig
    bad = start_node('kite_control', 'mavlink_bridge', '-r', '__node:=bad_bridge', '-p', 'fcu_url:=udpin:nowhere',
                     '-p', 'setpoint_rate_hz:=1.0')
    try:
        def reported(m):
            return any(s.name.endswith('bad_bridge') and s.level == DiagnosticStatus.ERROR
                       and 'HOST:PORT' in s.message for s in m.status)
        assert w.wait_for_message('/diagnostics', 30, reported) is not None, bad.output()
        out = bad.output()
        assert "'setpoint_rate_hz'" in out and 'udpin:nowhere' in out
        assert bad.alive()
    finally:
        assert bad.stop() == 0
