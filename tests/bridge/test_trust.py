"""The bridge believes only its autopilot: frames from other systems or components are dropped and
counted, a UDP link answers only the autopilot's address, acks addressed to another ground station
answer nothing, and with a signing key only validly signed frames get through (and ours are signed).
In-process Bridge on loopback UDP; the node against a spoofer: test_spoofing.py."""
import hashlib
import math
import os
import socket
import threading

import pytest
from mavpeer import Wire

from kite_control.mavlink import mavlink
from kite_control.mavlink.bridge import Bridge, BridgeSettings
from kite_control.mavlink.counters import Counters
from kite_control.mavlink.dispatch import BridgeContext, Dispatcher
from kite_control.mavlink.framing import FrameParser
from kite_control.mavlink.link import exposure
from kite_control.mavlink.signing import SignatureCheck, load_key, sign_outgoing
from kite_control.mavlink.sources import SourceFilter

from helpers.procs import free_udp_port, wait_for

KEY = hashlib.sha256(b'glider one').digest()
PITCH_TRUE, PITCH_FORGED = math.radians(10.0), math.radians(40.0)


def signed_wire(system=1, component=1, key=KEY, link_id=3):
    w = Wire(system, component)
    sign_outgoing(w.mav, key, link_id)
    return w


def decode(data: bytes):
    return FrameParser(Counters()).feed(data, end_of_packet=True)


def test_source_filter_counts_what_it_drops():
    c = Counters()
    f = SourceFilter(c, 1, 1)
    msgs = decode(Wire(1, 1).attitude(1) + Wire(42, 1).attitude(2) + Wire(42, 1).heartbeat() + Wire(1, 2).attitude(3)
                  + Wire(255, 190).heartbeat(mavlink.MAV_TYPE_GCS))
    assert [f.accept(m) for m in msgs] == [True, False, False, False, False]
    assert c.foreign_messages == 4
    assert f.summary() == '42/1: 2 (ATTITUDE 1, HEARTBEAT 1); 1/2: 1 (ATTITUDE 1); 255/190: 1 (HEARTBEAT 1)'
    assert f.last_foreign == 'HEARTBEAT from 255/190'
    anything = SourceFilter(Counters(), 1, 0)  # component 0: any component of the autopilot's system
    assert [anything.accept(m) for m in msgs] == [True, False, False, True, False]


def test_an_ack_for_another_ground_station_answers_nothing():
    ctx = BridgeContext()
    for to in ((254, 190), (255, 191)):
        (ack,) = decode(Wire(1, 1).pack(mavlink.MAVLink_command_ack_message(
            mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_RESULT_ACCEPTED, 0, 0, *to)))
        Dispatcher().dispatch(ack, ctx, 1.0)
    assert ctx.acks.mark() == 0 and ctx.acks_for_others == 2
    (ack,) = decode(Wire(1, 1).pack(mavlink.MAVLink_command_ack_message(  # MAVLink 1 style: no target fields
        mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_RESULT_ACCEPTED, 0, 0, 0, 0)))
    Dispatcher().dispatch(ack, ctx, 1.0)
    assert ctx.acks.mark() == 1


def test_signature_check_accepts_only_valid_fresh_signed_frames():
    c = Counters()
    p = FrameParser(c, SignatureCheck(KEY))
    w = signed_wire()
    first = w.attitude(1)
    assert [m.time_boot_ms for m in p.feed(first + w.attitude(2), True)] == [1, 2]
    assert p.feed(first, True) == [] and c.replayed == 1                          # captured and sent again
    assert p.feed(Wire(1, 1).attitude(3), True) == [] and c.unsigned_refused == 1  # unsigned, right ids
    v1 = mavlink.MAVLink(None, 1, 1)
    assert p.feed(bytes(mavlink.MAVLink_attitude_message(4, 0, 0, 0, 0, 0, 0).pack(v1, force_mavlink1=True)),
                  True) == [] and c.unsigned_refused == 2                         # MAVLink 1 cannot be signed
    forger = signed_wire(key=hashlib.sha256(b'a guess').digest())
    forger.mav.signing.timestamp = w.mav.signing.timestamp + 10 ** 9              # far in the future
    assert p.feed(forger.attitude(5), True) == [] and c.bad_signature == 1
    assert [m.time_boot_ms for m in p.feed(w.attitude(6), True)] == [6]           # the forgery locked nobody out
    assert c.messages_received == 3


def test_load_key(tmp_path):
    hexkey = tmp_path / 'hex.key'
    hexkey.write_text(KEY.hex() + '\n')
    os.chmod(hexkey, 0o600)
    assert load_key(str(hexkey)) == (KEY, '')
    phrase = tmp_path / 'phrase.key'
    phrase.write_text('glider one\n')
    key, warning = load_key(str(phrase))
    assert key == KEY and 'readable by others' in warning and 'chmod 600' in warning
    for text, words in (('', 'empty'), ('two\nlines\n', 'one line')):
        (tmp_path / 'bad.key').write_text(text)
        with pytest.raises(ValueError, match=words):
            load_key(str(tmp_path / 'bad.key'))
    with pytest.raises(ValueError, match='cannot read'):
        load_key(str(tmp_path / 'missing.key'))


def test_a_bad_key_file_keeps_the_link_closed_and_says_why(tmp_path):
    b = Bridge(BridgeSettings(fcu_url=f'udpin:127.0.0.1:{free_udp_port()}',
                              signing_key_file=str(tmp_path / 'missing.key')))
    assert not b.conn.ensure_open()
    assert 'missing.key' in b.status()['connection_error'] and 'link stays closed' in b.status()['connection_error']


def test_udp_listens_on_this_machine_by_default():
    assert BridgeSettings().fcu_url == 'udpin:127.0.0.1:14550' and exposure(BridgeSettings().fcu_url) == ''
    assert '0.0.0.0' in exposure('udpin:0.0.0.0:14550') and exposure('udpout:10.0.0.2:14550') == ''


class Peers:
    """A real autopilot (system 1) and a spoofer (system 42) on loopback UDP, and a running Bridge."""

    def __init__(self, **settings):
        self.port = free_udp_port()
        self.bridge = Bridge(BridgeSettings(fcu_url=f'udpin:127.0.0.1:{self.port}', reconnect_interval_s=0.1,
                                            **settings))
        self.bridge.start()
        self.ap, self.spoofer = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
        for s in (self.ap, self.spoofer):
            s.bind(('127.0.0.1', 0))
            s.settimeout(0.2)
        assert wait_for(lambda: self.bridge.conn.is_open, 5), self.bridge.conn.error

    def send(self, sock, data: bytes) -> None:
        sock.sendto(data, ('127.0.0.1', self.port))

    def received(self, sock) -> list:
        frames = []
        try:
            while True:
                data, sender = sock.recvfrom(65535)
                if sender == ('127.0.0.1', self.port):   # not a DDS participant that had this port before
                    frames += decode(data)
        except socket.timeout:
            return frames

    def close(self) -> None:
        self.bridge.stop()
        self.ap.close()
        self.spoofer.close()


def test_a_spoofer_beside_the_autopilot_changes_nothing_and_hears_nothing():
    peers = Peers()
    b, ap, spoof = peers.bridge, Wire(1, 1), Wire(42, 1)
    try:
        peers.send(peers.spoofer, spoof.heartbeat() + spoof.attitude(1, pitch=PITCH_FORGED))  # heard first
        peers.send(peers.ap, ap.heartbeat() + ap.attitude(2, pitch=PITCH_TRUE))
        assert wait_for(lambda: b.ctx.glider.autopilot_time_boot_ms == 2, 5)
        for k in range(20):
            peers.send(peers.spoofer, spoof.attitude(100 + k, pitch=PITCH_FORGED))
        assert wait_for(lambda: b.ctx.counters.foreign_messages >= 22, 5)
        assert b.ctx.glider.pitch_rad == pytest.approx(PITCH_TRUE) and b.ctx.glider.autopilot_time_boot_ms == 2
        b.set_pitch(0.05)
        assert wait_for(lambda: any(m.get_type() == 'SET_ATTITUDE_TARGET' for m in peers.received(peers.ap)), 5)
        assert peers.received(peers.spoofer) == []  # not one frame to the spoofer's address
        assert '42/1: 22 (ATTITUDE 21, HEARTBEAT 1)' in b.status()['foreign_sources']
        # a forged ACK (system 42) does not complete a release the autopilot never answered
        forged = spoof.pack(mavlink.MAVLink_command_ack_message(mavlink.MAV_CMD_DO_SET_SERVO,
                                                                mavlink.MAV_RESULT_ACCEPTED, 0, 0, 255, 190))
        stop = threading.Event()

        def forge():  # blind: an ack every 10 ms all through the release
            while not stop.wait(0.01):
                peers.send(peers.spoofer, forged)
        t = threading.Thread(target=forge)
        t.start()
        try:
            result = b.release(9, 1900, 0.2, 1)
        finally:
            stop.set()
            t.join()
        assert not result.success and result.message.startswith('no ack'), result
        assert 'COMMAND_ACK' in b.status()['foreign_sources']
    finally:
        peers.close()


def test_with_signing_only_signed_frames_count_and_ours_are_signed(tmp_path):
    key_file = tmp_path / 'glider.key'
    key_file.write_text('glider one\n')
    os.chmod(key_file, 0o600)
    peers = Peers(signing_key_file=str(key_file))
    b, ap = peers.bridge, signed_wire()
    try:
        peers.send(peers.ap, ap.heartbeat() + ap.attitude(1, pitch=PITCH_TRUE))
        assert wait_for(lambda: b.ctx.link.connected and b.ctx.glider.autopilot_time_boot_ms == 1, 5)
        peers.send(peers.spoofer, Wire(1, 1).attitude(2, pitch=PITCH_FORGED))  # the right ids, unsigned
        assert wait_for(lambda: b.ctx.counters.unsigned_refused == 1, 5)
        assert b.ctx.glider.pitch_rad == pytest.approx(PITCH_TRUE) and b.status()['signing'] == 'on'
        check = SignatureCheck(KEY)
        frames = []   # the bridge's heartbeat (1 Hz): signed with the key
        assert wait_for(lambda: frames.extend(peers.received(peers.ap)) or frames, 5)
        assert all(check.check(bytes(m.get_msgbuf())) is None for m in frames)
    finally:
        peers.close()
