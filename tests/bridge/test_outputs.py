"""What the bridge sends: the set-point stream, WINCH_STATUS and the release procedure."""
import math
import threading
from itertools import pairwise

import pytest
from mavpeer import decode_all

from kite_control.mavlink import mavlink
from kite_control.mavlink.release import AckBoard, ReleaseProcedure
from kite_control.mavlink.setpoint import TYPE_MASK, SetpointStreamer, attitude_target
from kite_control.mavlink.telemetry import euler_from_quat
from kite_control.mavlink.winch_status import G0, WinchSnapshot, WinchStatusSender, winch_status_message


def on_wire(msg):
    enc = mavlink.MAVLink(None, 255, 190)
    (decoded,) = decode_all(bytes(msg.pack(enc)))
    return decoded


def test_attitude_target_asks_for_pitch_only():
    m = on_wire(attitude_target(math.radians(20), 1.2, 5000, 1, 1))
    assert m.get_type() == 'SET_ATTITUDE_TARGET' and (m.target_system, m.target_component) == (1, 1)
    assert m.type_mask == TYPE_MASK == 1 | 2 | 4 | 64  # body rates and thrust ignored, attitude used
    w, x, y, z = m.q
    roll, pitch, yaw = euler_from_quat((x, y, z, w))
    assert (roll, pitch, yaw) == pytest.approx((0.0, math.radians(20), 1.2), abs=1e-6)


def test_setpoint_stream_rate_and_stop_when_controller_goes_quiet():
    s = SetpointStreamer(rate_hz=10.0, stale_after_s=1.0)
    sends = []
    t = 0.0
    while t < 5.0:
        if t < 2.0 and abs((t * 1000) % 200) < 1e-6:  # controller at 5 Hz for 2 s
            assert s.update(0.3, t) is None
        if s.due(t) is not None:
            sends.append(t)
        t = round(t + 0.001, 3)
    in_stream = [x for x in sends if x <= 2.0]
    assert len(in_stream) >= 20  # 10 Hz
    assert max(sends) <= 2.8 + 1.0 + 1e-9  # last update at 1.8 s, stale after 1 s
    assert s.due(4.0) is None and not s.active(4.0)


def test_a_changed_setpoint_goes_out_at_once_but_not_faster_than_a_servo_frame():
    s = SetpointStreamer(rate_hz=10.0, min_interval_s=0.02)
    s.update(0.1, 0.0)
    assert s.due(0.0) == 0.1
    assert s.due(0.05) is None  # same value: waits for its 100 ms slot
    s.update(0.2, 0.05)
    assert s.due(0.05) == 0.2  # changed: at once
    s.update(0.3, 0.055)
    assert s.due(0.06) is None and s.due(0.07) == 0.3  # but 20 ms after the previous frame
    sends = [t for t in (k * 0.001 for k in range(70, 400)) if s.due(t) is not None]
    assert len(sends) == 3  # back to the 10 Hz stream


def test_setpoint_refuses_nonsense():
    s = SetpointStreamer()
    assert 'refused' in s.update(float('nan'), 0.0)
    assert 'refused' in s.update(2.0, 0.0)
    assert s.due(0.0) is None and s.refused == 2


def test_winch_status_units():
    snap = WinchSnapshot(cable_length_m=152.5, cable_speed_mps=3.2, tension_n=151.5, battery_voltage_v=23.4,
                         main_current_a=-11.5)
    m = on_wire(winch_status_message(snap, 123456789))
    assert m.get_msgId() == 9005
    assert m.tension == pytest.approx(151.5 / G0, rel=1e-6)  # kg as MAVLink defines it
    assert (m.line_length, m.speed, m.voltage, m.current) == pytest.approx((152.5, 3.2, 23.4, -11.5), rel=1e-6)
    assert m.status & mavlink.MAV_WINCH_STATUS_HEALTHY and m.status & mavlink.MAV_WINCH_STATUS_MOVING
    assert m.time_usec == 123456789


def test_winch_status_sender_rate_and_staleness():
    ws = WinchStatusSender(rate_hz=2.0, stale_after_s=2.0)
    assert ws.due(0.0) is None
    snap = WinchSnapshot(1, 0, 0, 24, 0)
    sends = []
    for k in range(400):  # updates at 100 Hz for 4 s
        t = k * 0.01
        ws.update(snap, t)
        if ws.due(t):
            sends.append(t)
    assert len(sends) == 8
    assert ws.due(10.0) is None  # no WinchState for 6 s: nothing sent


def test_winch_status_sender_keeps_half_a_second_after_a_late_start_or_a_stale_spell():
    ws = WinchStatusSender(rate_hz=2.0, stale_after_s=2.0)
    snap = WinchSnapshot(1, 0, 0, 24, 0)
    sends = []
    for start in (1000.0, 1010.0):  # a process clock far from 0, then 6 s without a WinchState
        for k in range(300):
            t = start + k * 0.01
            ws.update(snap, t)
            if ws.due(t):
                sends.append(t)
    gaps = [b - a for a, b in pairwise(sends)]
    assert len(sends) == 12 and sends[0] == 1000.0 and sends[6] == 1010.0
    assert all(g == pytest.approx(0.5, abs=0.011) for g in gaps[:5] + gaps[6:]), gaps


class FakeAutopilot:
    """Receives the bridge's commands; answers the n-th one with `result`."""

    def __init__(self, acks: AckBoard, answer_on: int, results=(mavlink.MAV_RESULT_ACCEPTED,)):
        self.acks, self.answer_on, self.results, self.sent = acks, answer_on, results, []

    def send(self, msg):
        self.sent.append(on_wire(msg))
        if len(self.sent) == self.answer_on:
            for i, r in enumerate(self.results):
                threading.Timer(0.02 + 0.05 * i, self.acks.deliver, (msg.command, r, 0.0)).start()


def test_release_accepted_first_time():
    acks = AckBoard()
    ap = FakeAutopilot(acks, answer_on=1)
    r = ReleaseProcedure(ap.send, acks).run(9, 1900, timeout_s=1.0, retries=2)
    assert r.success and r.attempts == 1 and r.mav_result == 0 and 'accepted after 1 attempt' in r.message
    cmd = ap.sent[0]
    assert cmd.command == mavlink.MAV_CMD_DO_SET_SERVO and (cmd.param1, cmd.param2) == (9, 1900)


def test_release_retries_then_accepted_with_confirmation_counting():
    acks = AckBoard()
    ap = FakeAutopilot(acks, answer_on=3)
    r = ReleaseProcedure(ap.send, acks).run(9, 1900, timeout_s=0.1, retries=2)
    assert r.success and r.attempts == 3
    assert [c.confirmation for c in ap.sent] == [0, 1, 2]


def test_release_no_ack_says_so():
    acks = AckBoard()
    ap = FakeAutopilot(acks, answer_on=99)
    r = ReleaseProcedure(ap.send, acks).run(9, 1900, timeout_s=0.05, retries=2)
    assert not r.success and r.mav_result == 255 and r.attempts == 3
    assert r.message.startswith('no ack after 3 attempts')


def test_release_denied_and_in_progress():
    acks = AckBoard()
    r = ReleaseProcedure(FakeAutopilot(acks, 1, (mavlink.MAV_RESULT_DENIED,)).send, acks).run(9, 1900, 0.5, 0)
    assert not r.success and r.mav_result == mavlink.MAV_RESULT_DENIED and 'MAV_RESULT_DENIED' in r.message
    acks = AckBoard()
    ap = FakeAutopilot(acks, 1, (mavlink.MAV_RESULT_IN_PROGRESS, mavlink.MAV_RESULT_ACCEPTED))
    r = ReleaseProcedure(ap.send, acks).run(9, 1900, 0.5, 0)
    assert r.success and r.attempts == 1


def test_release_refuses_bad_arguments():
    r = ReleaseProcedure(lambda m: None, AckBoard()).run(0, 1900, 0.1, 0)
    assert not r.success and r.attempts == 0 and 'servo 0' in r.message


def test_spoiler_goes_out_as_do_set_actuator_on_a_change_and_once_a_second():
    from kite_control.mavlink.spoiler import SpoilerSender, actuator_command
    m = on_wire(actuator_command(0.4, 2, 1, 1))
    assert m.get_type() == 'COMMAND_LONG' and m.command == mavlink.MAV_CMD_DO_SET_ACTUATOR
    assert m.param2 == pytest.approx(0.4) and all(math.isnan(p) for p in (m.param1, m.param3, m.param4))
    s = SpoilerSender(min_change=0.01, refresh_s=1.0)
    assert s.due(0.0) is None                       # nothing from the controller yet
    assert s.update(0.0) is None and s.due(0.0) == 0.0
    s.update(0.005)
    assert s.due(0.5) is None                       # below min_change, before the refresh
    assert s.due(1.0) == 0.005                      # the refresh repeats the latest value
    s.update(0.3)
    assert s.due(1.02) == 0.3 and s.sent == 3
    assert 'must be within 0-1' in s.update(1.2) and 'must be within 0-1' in s.update(math.nan)
    assert s.fraction == 0.3
