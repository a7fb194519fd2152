"""Each handler on messages encoded by pymavlink, decoded by the framer as on the wire."""
import math

import pytest
from mavpeer import Wire

from kite_control.mavlink import mavlink
from kite_control.mavlink.counters import Counters
from kite_control.mavlink.dispatch import BridgeContext, Dispatcher
from kite_control.mavlink.framing import FrameParser
from kite_control.mavlink.link import LinkMonitor
from kite_control.mavlink.telemetry import euler_from_quat, quat_from_euler


def wire_roundtrip(msg, system=1, component=1):
    w = Wire(system, component)
    (decoded,) = FrameParser(Counters()).feed(w.pack(msg))
    return decoded


def dispatch(msg, ctx=None, now=10.0, system=1, component=1):
    ctx = ctx or BridgeContext()
    out = Dispatcher().dispatch(wire_roundtrip(msg, system, component), ctx, now)
    return ctx, out


def test_attitude_fills_state_in_ned_and_imu_in_enu_flu():
    ctx, out = dispatch(mavlink.MAVLink_attitude_message(1234, 0.1, 0.35, 0.5, 0.01, -0.02, 0.03))
    g = ctx.glider
    assert out == {'imu', 'state'}
    assert g.roll_rad == pytest.approx(0.1) and g.pitch_rad == pytest.approx(0.35) and g.yaw_rad == pytest.approx(0.5)
    assert g.pitch_rate_radps == pytest.approx(-0.02)
    roll, pitch, yaw = euler_from_quat(g.imu.orientation)
    # REP-103: nose up is a negative rotation about the left (y) axis; yaw counter-clockwise from east
    assert roll == pytest.approx(0.1, abs=1e-6)
    assert pitch == pytest.approx(-0.35, abs=1e-6)
    assert yaw == pytest.approx(math.pi / 2 - 0.5, abs=1e-6)
    assert g.imu.angular_velocity == pytest.approx((0.01, 0.02, -0.03), abs=1e-7)
    assert sum(v * v for v in g.imu.orientation) == pytest.approx(1.0)


def test_attitude_with_nan_is_rejected_and_state_kept():
    ctx, _ = dispatch(mavlink.MAVLink_attitude_message(1, 0.1, 0.2, 0.3, 0, 0, 0))
    _, out = dispatch(mavlink.MAVLink_attitude_message(2, float('nan'), 0.2, 0.3, 0, 0, 0), ctx)
    assert out == set() and ctx.glider.roll_rad == pytest.approx(0.1) and ctx.rejections == 1
    assert 'ATTITUDE' in ctx.last_rejection


def test_global_position_int_scaling():
    msg = mavlink.MAVLink_global_position_int_message(5, int(-33.9249e7), int(151.1868e7), 123456, 78900,
                                                      -150, 275, -42, 27150)
    ctx, out = dispatch(msg)
    g = ctx.glider
    assert out == {'fix', 'state'}
    assert g.latitude_deg == pytest.approx(-33.9249) and g.longitude_deg == pytest.approx(151.1868)
    assert g.altitude_m == pytest.approx(123.456) and g.relative_altitude_m == pytest.approx(78.9)
    assert (g.velocity_north_mps, g.velocity_east_mps, g.velocity_down_mps) == pytest.approx((-1.5, 2.75, -0.42))
    assert g.heading_deg == pytest.approx(271.5)
    assert g.fix.altitude_m == pytest.approx(123.456)


def test_global_position_unknown_heading_leaves_heading():
    ctx, _ = dispatch(mavlink.MAVLink_global_position_int_message(5, 0, 0, 0, 0, 0, 0, 0, 65535))
    assert math.isnan(ctx.glider.heading_deg)


def test_vfr_hud_and_sys_status():
    ctx, out = dispatch(mavlink.MAVLink_vfr_hud_message(21.5, 18.25, 274, 0, 130.0, 1.5))
    assert out == {'state'}
    g = ctx.glider
    assert (g.airspeed_mps, g.groundspeed_mps, g.climb_rate_mps, g.heading_deg) == pytest.approx(
        (21.5, 18.25, 1.5, 274))
    dispatch(mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 11870, -1, -1, 0, 0, 0, 0, 0, 0), ctx)
    assert g.battery_voltage_v == pytest.approx(11.87)
    dispatch(mavlink.MAVLink_sys_status_message(0, 0, 0, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0), ctx)
    assert math.isnan(g.battery_voltage_v)


def hb(mav_type=mavlink.MAV_TYPE_FIXED_WING):
    return mavlink.MAVLink_heartbeat_message(mav_type, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 4, 3)


def test_heartbeat_from_the_autopilot_brings_the_link_up_once():
    ctx = BridgeContext(link=LinkMonitor(3.0))
    _, out = dispatch(hb(), ctx, now=1.0)
    assert out == {'link'} and ctx.link.connected
    _, out = dispatch(hb(), ctx, now=2.0)
    assert out == set() and ctx.link.heartbeats == 2


@pytest.mark.parametrize('system,component,mav_type', [(2, 1, mavlink.MAV_TYPE_FIXED_WING),
                                                       (1, 1, mavlink.MAV_TYPE_GCS),
                                                       (1, 154, mavlink.MAV_TYPE_FIXED_WING)])
def test_heartbeats_not_from_the_autopilot_are_ignored(system, component, mav_type):
    ctx = BridgeContext()
    dispatch(hb(mav_type), ctx, system=system, component=component)
    assert not ctx.link.connected and ctx.link.heartbeats == 0


def test_link_monitor_times_out():
    m = LinkMonitor(3.0)
    assert math.isinf(m.age(0.0))
    m.heartbeat(10.0)
    assert not m.check(12.9) and m.connected
    assert m.check(13.01) and not m.connected and m.losses == 1
    assert not m.check(20.0)  # reported once


def test_command_ack_reaches_the_ack_board():
    ctx = BridgeContext()
    mark = ctx.acks.mark()
    dispatch(mavlink.MAVLink_command_ack_message(mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_RESULT_DENIED, 0, 0,
                                                 255, 190), ctx)
    assert ctx.acks.wait(mavlink.MAV_CMD_DO_SET_SERVO, mark, 0.0)[0] == mavlink.MAV_RESULT_DENIED


def test_dispatcher_registry_unhandled_errors_and_rate_cap():
    ctx = BridgeContext()
    d = Dispatcher(max_rate_hz=10.0)
    seen = []
    d.register('SYSTEM_TIME', lambda msg, c, now: seen.append(msg.time_unix_usec) or {'state'})
    assert d.dispatch(wire_roundtrip(mavlink.MAVLink_system_time_message(42, 0)), ctx, 0.0) == {'state'}
    assert seen == [42]
    d.dispatch(wire_roundtrip(mavlink.MAVLink_gps_raw_int_message(0, 0, 0, 0, 0, 0, 0, 0, 0, 0)), ctx, 0.0)
    assert d.unhandled == 1
    d.register('TIMESYNC', lambda msg, c, now: 1 / 0)
    assert d.dispatch(wire_roundtrip(mavlink.MAVLink_timesync_message(1, 2)), ctx, 0.0) == set()
    assert d.handler_errors == 1 and 'ZeroDivisionError' in d.last_error
    att = wire_roundtrip(mavlink.MAVLink_attitude_message(1, 0, 0, 0, 0, 0, 0))
    outs = [d.dispatch(att, ctx, 1.0 + k * 0.001) for k in range(10)]  # a burst of 10 in 10 ms
    assert outs[0] == {'imu', 'state'} and sum(1 for o in outs if o) == 2  # 10 Hz x 0.2 s burst allowance
    outs = [d.dispatch(att, ctx, 2.0 + k * 0.01) for k in range(1000)]  # 10 s of a 100 Hz flood
    assert 95 <= sum(1 for o in outs if o) <= 105  # held to 10 Hz on average
    assert ctx.counters.rate_limited == 8 + 1000 - sum(1 for o in outs if o)


def test_quat_from_euler_roundtrip():
    for angles in [(0.0, 0.0, 0.0), (0.3, -0.2, 2.5), (-1.0, 0.7, -3.0)]:
        assert euler_from_quat(quat_from_euler(*angles)) == pytest.approx(angles, abs=1e-9)
