"""The MP2028 emulator against a fake plant, over a real loopback UDP socket pair (no ROS)."""
import math
import os
import time
from dataclasses import dataclass, field

import pytest
from mavlink_peer import Gcs, free_udp_port, mavlink, mavutil

from kite_sim.mavlink_emulator import EmulatorSettings, MavlinkEmulator, ned_to_geodetic, pitch_from_quaternion

assert os.environ.get('MAVLINK20')


@dataclass
class Point:
    x: float
    y: float
    z: float


@dataclass
class FakeTruth:  # the fields of kite_sim.truth.Truth the emulator reads
    glider_position_m: Point = field(default_factory=lambda: Point(120.0, -35.0, -80.0))
    ground_velocity_mps: Point = field(default_factory=lambda: Point(3.0, 4.0, -1.5))
    roll_rad: float = 0.05
    pitch_rad: float = 0.31
    yaw_rad: float = -0.4
    roll_rate_radps: float = 0.01
    pitch_rate_radps: float = -0.02
    yaw_rate_radps: float = 0.03
    airspeed_mps: float = 23.5
    events: int = 0
    active_faults: int = 0


class FakePlant:
    def __init__(self):
        self.state = FakeTruth()
        self.setpoints = []
        self.releases = 0
        self.spoiler = 0.0

    def truth(self):
        return self.state

    def set_pitch_setpoint(self, pitch_rad):
        if abs(pitch_rad) > math.radians(60.0):  # as kite_sim.plant.Plant
            raise ValueError(f'pitch set-point {pitch_rad!r} rad is not in [-60, 60] deg')
        self.setpoints.append(pitch_rad)

    def release_cable(self):
        self.releases += 1

    def set_spoiler(self, fraction):
        if not 0.0 <= fraction <= 1.0:        # as kite_sim.plant.Plant
            raise ValueError(f'spoiler {fraction!r} is not in [0, 1]')
        self.spoiler = fraction


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


@pytest.fixture
def rig():
    port = free_udp_port()
    gcs = Gcs(port)
    plant, clock = FakePlant(), Clock()
    link = mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}', source_system=1, source_component=1)
    emu = MavlinkEmulator(plant, link, clock, EmulatorSettings(release_servo=9))
    yield gcs, emu, plant, clock
    gcs.close()
    link.close()


def run(emu, clock, seconds, dt=0.01, gcs=None):
    """Advance the fake clock, polling as the node does; the GCS drains as it goes (socket buffers are finite)."""
    for i in range(int(round(seconds / dt))):
        clock.t += dt
        emu.poll(clock.t)
        if gcs is not None and i % 10 == 0:
            gcs.drain()


def step_until(cond, emu, clock, timeout_s=5.0):
    """Poll the emulator (1 ms of fake time at a time) until cond() holds or the wall-clock deadline."""
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        run(emu, clock, 0.001, dt=0.001)
    return cond()


def sent(emu):
    return sum(emu.counters.sent.values())


def connect(gcs, emu, clock):
    """Poll until the GCS has heard a heartbeat (it then knows where to answer)."""
    hb = gcs.wait_for('HEARTBEAT', 5.0, step=lambda: run(emu, clock, 0.01))
    assert hb is not None
    return hb


def test_heartbeat_is_a_mavlink2_fixed_wing_generic_autopilot_system_1_component_1(rig):
    gcs, emu, _, clock = rig
    hb = connect(gcs, emu, clock)
    assert hb.type == mavlink.MAV_TYPE_FIXED_WING
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_GENERIC
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.get_msgbuf()[0] == 0xFD  # MAVLink 2 framing
    assert hb.system_status == mavlink.MAV_STATE_ACTIVE


def test_rates_heartbeat_1hz_telemetry_5hz_by_default(rig):
    gcs, emu, _, clock = rig
    run(emu, clock, 10.0, gcs=gcs)
    assert gcs.wait_received(sent(emu))
    counts = {k: len(gcs.of(k)) for k in ('HEARTBEAT', 'ATTITUDE', 'VFR_HUD', 'GLOBAL_POSITION_INT', 'SYS_STATUS')}
    assert 10 <= counts.pop('HEARTBEAT') <= 11
    for kind, n in counts.items():
        assert 50 <= n <= 51, (kind, n)


def test_telemetry_rate_is_configurable_and_set_message_interval_is_honoured(rig):
    gcs, emu, _, clock = rig
    emu.set_telemetry_rate(10.0)
    connect(gcs, emu, clock)
    gcs.send_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 20000)  # 50 Hz
    ack = gcs.wait_for('COMMAND_ACK', 5.0, step=lambda: run(emu, clock, 0.01))
    assert ack.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert gcs.wait_received(sent(emu))
    gcs.messages.clear()
    before = sent(emu)
    run(emu, clock, 4.0, gcs=gcs)
    assert gcs.wait_received(sent(emu) - before)
    assert 199 <= len(gcs.of('ATTITUDE')) <= 201
    assert 39 <= len(gcs.of('VFR_HUD')) <= 41


def test_telemetry_is_the_plant_truth(rig):
    gcs, emu, plant, clock = rig
    run(emu, clock, 0.5)
    assert gcs.wait_received(sent(emu))
    att, gpi, hud = (gcs.of(kind)[-1] for kind in ('ATTITUDE', 'GLOBAL_POSITION_INT', 'VFR_HUD'))
    s, t = emu.settings, plant.state
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((t.roll_rad, t.pitch_rad, t.yaw_rad), abs=1e-6)
    assert (att.rollspeed, att.pitchspeed, att.yawspeed) == pytest.approx((0.01, -0.02, 0.03), abs=1e-6)
    # 120 m north of home is 120 / 6378137 rad of latitude; 35 m west shrinks longitude by cos(lat)
    assert gpi.lat == round((s.home_lat_deg + math.degrees(120.0 / 6378137.0)) * 1e7)
    expected_lon = s.home_lon_deg - math.degrees(35.0 / (6378137.0 * math.cos(math.radians(s.home_lat_deg))))
    assert gpi.lon == round(expected_lon * 1e7)
    assert gpi.relative_alt == 80000 and gpi.alt == round((s.home_alt_m + 80.0) * 1000)
    assert (gpi.vx, gpi.vy, gpi.vz) == (300, 400, -150)
    assert gpi.hdg == round(math.degrees(-0.4) % 360 * 100)
    assert hud.airspeed == pytest.approx(23.5) and hud.groundspeed == pytest.approx(5.0)
    assert hud.climb == pytest.approx(1.5) and hud.alt == pytest.approx(s.home_alt_m + 80.0)
    assert hud.heading == round(math.degrees(-0.4) % 360)


def test_the_plants_own_lat_lon_alt_are_preferred(rig):
    gcs, emu, plant, clock = rig
    plant.state.lat_deg, plant.state.lon_deg, plant.state.alt_m = -27.5, 151.9, 765.0
    run(emu, clock, 0.5)
    assert gcs.wait_received(sent(emu))
    gpi = gcs.of('GLOBAL_POSITION_INT')[-1]
    assert (gpi.lat, gpi.lon, gpi.alt) == (-275000000, 1519000000, 765000)
    assert gpi.relative_alt == 80000


def test_pitch_setpoint_from_set_attitude_target_honours_the_type_mask(rig):
    gcs, emu, plant, clock = rig
    connect(gcs, emu, clock)
    gcs.send_pitch(math.radians(20.0))
    received = emu.counters.received
    assert step_until(lambda: received.get('SET_ATTITUDE_TARGET', 0) == 1, emu, clock)
    assert plant.setpoints == [pytest.approx(math.radians(20.0), abs=1e-6)]
    gcs.send_pitch(0.5, type_mask=mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE)  # rates only
    gcs.send_pitch(0.5, q=[0.0, 0.0, 0.0, 0.0])                                       # not a rotation
    gcs.send_pitch(math.radians(75.0))                                                # the plant refuses it
    assert step_until(lambda: received.get('SET_ATTITUDE_TARGET', 0) == 4, emu, clock)
    assert len(plant.setpoints) == 1 and emu.counters.refused_setpoints == 2


def test_release_is_acknowledged_and_a_wrong_servo_is_denied(rig):
    gcs, emu, plant, clock = rig
    connect(gcs, emu, clock)
    step = lambda: run(emu, clock, 0.01)  # noqa: E731
    gcs.send_servo(5)
    ack = gcs.wait_for('COMMAND_ACK', 5.0, step=step)
    assert ack.command == mavlink.MAV_CMD_DO_SET_SERVO and ack.result == mavlink.MAV_RESULT_DENIED
    assert (ack.target_system, ack.target_component) == (255, 190)
    assert plant.releases == 0
    gcs.send_servo(9)
    ack = gcs.wait_for('COMMAND_ACK', 5.0, step=step)
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED and plant.releases == 1 and emu.released


def test_spoiler_from_do_set_actuator_refused_out_of_range_and_retracted_when_the_commands_stop(rig):
    from kite_control.mavlink.spoiler import actuator_command
    gcs, emu, plant, clock = rig
    connect(gcs, emu, clock)
    step = lambda: run(emu, clock, 0.01)  # noqa: E731
    gcs.conn.mav.send(actuator_command(0.4, 1, 1, 1))
    ack = gcs.wait_for('COMMAND_ACK', 5.0, step=step)
    assert ack.command == mavlink.MAV_CMD_DO_SET_ACTUATOR and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert plant.spoiler == pytest.approx(0.4)
    gcs.conn.mav.send(actuator_command(1.5, 1, 1, 1))
    assert gcs.wait_for('COMMAND_ACK', 5.0, step=step).result == mavlink.MAV_RESULT_DENIED
    gcs.conn.mav.send(actuator_command(0.9, 2, 1, 1))            # another actuator: spoiler's param is NaN, kept
    assert gcs.wait_for('COMMAND_ACK', 5.0, step=step).result == mavlink.MAV_RESULT_ACCEPTED
    assert plant.spoiler == pytest.approx(0.4)
    run(emu, clock, emu.settings.spoiler_timeout_s + 0.1)   # the ground station falls silent
    assert plant.spoiler == 0.0


def test_commands_for_another_system_are_ignored(rig):
    gcs, emu, plant, clock = rig
    connect(gcs, emu, clock)
    gcs.send_servo(9, target_system=7)
    assert step_until(lambda: emu.counters.not_for_us == 1, emu, clock)
    assert gcs.wait_received(sent(emu)) and not gcs.of('COMMAND_ACK')
    assert plant.releases == 0


def test_link_loss_sends_nothing_and_ignores_input(rig):
    gcs, emu, plant, clock = rig
    connect(gcs, emu, clock)
    assert gcs.wait_received(sent(emu))
    sent_before = dict(emu.counters.sent)
    plant.state.active_faults = 8
    gcs.send_servo(9)
    gcs.send_pitch(0.3)
    assert step_until(lambda: emu.counters.dropped_link_loss == 2, emu, clock)
    run(emu, clock, 3.0)
    assert emu.counters.sent == sent_before and plant.releases == 0 and plant.setpoints == []
    n_before = len(gcs.messages)
    plant.state.active_faults = 0
    run(emu, clock, 0.01)
    hb = gcs.wait_for('HEARTBEAT', 5.0)
    assert hb is not None
    # on loopback the order is kept: the first message after the loss is the new heartbeat
    assert gcs.messages[n_before].get_type() in ('HEARTBEAT', 'ATTITUDE', 'VFR_HUD', 'GLOBAL_POSITION_INT',
                                                 'SYS_STATUS')
    assert all(m.time_boot_ms >= int((clock.t - 0.02 - emu._boot_s) * 1000)
               for m in gcs.messages[n_before:] if hasattr(m, 'time_boot_ms'))
    assert plant.releases == 0  # the command sent during the loss is not acted on afterwards


def test_bad_bytes_are_counted_and_valid_frames_still_get_through(rig):
    gcs, emu, plant, clock = rig
    connect(gcs, emu, clock)
    gcs.send_raw(b'\xfd\x09garbage-that-is-not-mavlink')
    frame = bytearray(mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_DO_SET_SERVO, 0, 9, 2000,
                                                           0, 0, 0, 0, 0).pack(gcs.conn.mav))
    frame[-1] ^= 0xFF  # bad CRC
    gcs.send_raw(bytes(frame))
    gcs.send_servo(9)
    ack = gcs.wait_for('COMMAND_ACK', 5.0, step=lambda: run(emu, clock, 0.01))
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED and plant.releases == 1
    assert emu.counters.bad_data >= 2


def test_heartbeat_state_follows_ground_and_crash_events(rig):
    gcs, emu, plant, clock = rig
    plant.state.events = 16
    assert connect(gcs, emu, clock).system_status == mavlink.MAV_STATE_STANDBY
    plant.state.events = 4
    hb = gcs.wait_for('HEARTBEAT', 5.0, where=lambda m: m.system_status != mavlink.MAV_STATE_STANDBY,
                      step=lambda: run(emu, clock, 0.05))
    assert hb.system_status == mavlink.MAV_STATE_CRITICAL


def test_geometry_helpers():
    q = [math.cos(0.15), 0.0, math.sin(0.15), 0.0]
    assert pitch_from_quaternion(*q) == pytest.approx(0.3)
    lat, lon, alt = ned_to_geodetic(0.0, 0.0, -10.0, 10.0, 20.0, 5.0)
    assert (lat, lon, alt) == (10.0, 20.0, 15.0)


def test_a_transport_error_is_counted_not_raised():
    class Broken:
        def recv(self, n=None):
            raise ConnectionResetError(104, 'Connection reset by peer')

        def write(self, buf):
            pass
    emu = MavlinkEmulator(FakePlant(), Broken(), Clock())
    emu.poll(1000.0)
    assert emu.counters.transport_errors == 1 and emu.counters.sent['HEARTBEAT'] == 1
