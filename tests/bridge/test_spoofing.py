"""Acceptance: the real mavlink_bridge node with a spoofing peer (system 42) sending ATTITUDE pitch 40 deg
beside the real autopilot (system 1, pitch 10 deg): /glider/state stays at 10 deg, the spoofer's frames
are counted on /diagnostics, it receives no frame of ours, and its forged COMMAND_ACKs do not complete a
cable release the autopilot never answered."""
import math
import socket
import threading

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from mavpeer import Wire

from kite_common.qos import STREAM
from kite_control.mavlink import mavlink
from kite_interfaces.msg import GliderState
from kite_interfaces.srv import ReleaseCable

from helpers.procs import free_udp_port, start_node
from helpers.ros import Watcher

pytestmark = pytest.mark.integration
PITCH_TRUE_RAD, PITCH_FORGED_RAD = math.radians(10.0), math.radians(40.0)


class Peer:
    """Sends HEARTBEAT at 1 Hz and ATTITUDE at rate_hz as system/component, optionally a forged
    COMMAND_ACK (DO_SET_SERVO accepted) with every ATTITUDE; keeps the datagrams the bridge sends it."""

    def __init__(self, bridge_port: int, system: int, pitch_rad: float, rate_hz: float, forge_acks=False):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', 0))
        self.sock.settimeout(1.0 / rate_hz)
        self.dest, self.wire, self.pitch_rad = ('127.0.0.1', bridge_port), Wire(system, 1), pitch_rad
        self.forge_acks = forge_acks
        self.received, self.sent = [], 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        k = 0
        while not self._stop.is_set():
            data = self.wire.attitude(k, pitch=self.pitch_rad) + (self.wire.heartbeat() if k % 10 == 0 else b'')
            if self.forge_acks:
                data += self.wire.pack(mavlink.MAVLink_command_ack_message(
                    mavlink.MAV_CMD_DO_SET_SERVO, mavlink.MAV_RESULT_ACCEPTED, 0, 0, 255, 190))
            self.sock.sendto(data, self.dest)
            self.sent += 1
            k += 1
            try:
                data, sender = self.sock.recvfrom(65535)
            except (socket.timeout, OSError):
                continue
            # only the bridge's socket counts: a DDS participant that had this port before may still send to it
            if sender == self.dest:
                self.received.append(data)

    def close(self):
        self._stop.set()
        self._thread.join(2)
        self.sock.close()


def _bridge_values(m):
    for s in m.status:
        if s.name.endswith('mavlink_bridge'):
            return s, {kv.key: kv.value for kv in s.values}
    return None, {}


def test_a_spoofer_beside_the_autopilot():
    port = free_udp_port()
    node = start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}',
                      '-p', 'release_timeout_s:=0.3', '-p', 'release_retries:=1')
    w = Watcher('spoof_watcher')
    w.subscribe(GliderState, '/glider/state', STREAM)
    w.subscribe(DiagnosticArray, '/diagnostics')
    peers = []
    try:
        assert w.wait_for_node('mavlink_bridge', 60), node.output()
        peers.append(Peer(port, 42, PITCH_FORGED_RAD, 50.0, forge_acks=True))  # the spoofer talks first
        peers.append(Peer(port, 1, PITCH_TRUE_RAD, 10.0))
        spoofer, autopilot = peers
        assert w.wait_for_message('/glider/state', 60, lambda m: m.link_ok) is not None, node.output()
        n0 = w.count('/glider/state')
        assert w.wait_for(lambda: w.count('/glider/state') > n0 + 30, 30)
        pitches = {round(math.degrees(m.pitch_rad), 6) for m in list(w.messages['/glider/state'])
                   if not math.isnan(m.pitch_rad)}
        assert pitches == {10.0}, pitches  # every state ever published: the autopilot's pitch, never 40 deg
        diag = w.wait_for_message('/diagnostics', 30, lambda m: int(_bridge_values(m)[1].get('foreign_messages', 0))
                                  > 100)
        assert diag is not None, node.output()
        status, values = _bridge_values(diag)
        assert '42/1' in values['foreign_sources'] and 'ATTITUDE' in values['foreign_sources'], values
        assert status.level in (b'\x01', 1) and 'not from the autopilot refused' in status.message, status
        req = ReleaseCable.Request(origin='spoof test')
        res = w.call(ReleaseCable, '/mavlink_bridge/release_cable', req, 20.0)
        assert not res.success and res.mav_result == 255 and res.message.startswith('no ack'), res.message
        assert autopilot.received, 'the autopilot hears the bridge'
        assert spoofer.received == [], f'{len(spoofer.received)} datagrams went to the spoofer'
    finally:
        for p in peers:
            p.close()
        w.close()
        assert node.stop() == 0
    print(f'spoofer: {spoofer.sent} datagrams (ATTITUDE pitch 40 deg, forged ACKs); /glider/state pitch '
          f'{sorted(pitches)} deg; diagnostics: level {status.level!r}, '
          f'foreign_messages {values["foreign_messages"]}, {values["foreign_sources"]}; release: {res.message}')
