"""A pymavlink peer in the test process that plays the MP2028 over loopback UDP (system 1, component 1)."""
from __future__ import annotations

import math
import socket
import threading
import time
from collections import defaultdict

from kite_control.mavlink import mavlink

from helpers.procs import free_udp_port  # noqa: F401  (re-exported for the tests here)


class FakeAutopilot:
    def __init__(self, bridge_port: int, rate_hz: float = 10.0):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(('127.0.0.1', 0))
        self.sock.settimeout(0.005)
        self.dest = ('127.0.0.1', bridge_port)
        self.mav = mavlink.MAVLink(None, 1, 1)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        self.period_s = 1.0 / rate_hz
        self.heartbeat_on = True
        self.telemetry_on = True
        self.ack_result = mavlink.MAV_RESULT_ACCEPTED  # None: never answer
        self.received = defaultdict(list)  # type -> [(monotonic, msg)]
        self.sent_attitude = {}  # time_boot_ms -> (monotonic send time, roll, pitch, yaw)
        self.last_heartbeat_sent = None
        self.heartbeats_sent = 0
        self.k = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def send(self, msg) -> None:
        self.sock.sendto(bytes(msg.pack(self.mav)), self.dest)
        self.mav.seq = (self.mav.seq + 1) % 256

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.dest)

    def values(self, k: int):
        """Telemetry of step k: every field moves, so a stale value cannot pass for a fresh one."""
        return dict(roll=0.05 * math.sin(k / 7), pitch=0.1 + 0.002 * (k % 100), yaw=1.0 + 0.001 * k,
                    lat=47.3769 + 1e-6 * k, lon=8.5417 - 1e-6 * k, alt=410.0 + 0.01 * k)

    def telemetry(self) -> None:
        k = self.k
        v = self.values(k)
        ms = 1000 + k
        with self._lock:
            self.sent_attitude[ms] = (time.monotonic(), v['roll'], v['pitch'], v['yaw'])
        self.send(self.mav.attitude_encode(ms, v['roll'], v['pitch'], v['yaw'], 0.01, 0.02, 0.03))
        self.send(self.mav.global_position_int_encode(ms, int(round(v['lat'] * 1e7)), int(round(v['lon'] * 1e7)),
                                                      int(v['alt'] * 1000), int((v['alt'] - 400) * 1000),
                                                      120, -80, -15, 27000))
        self.send(self.mav.vfr_hud_encode(21.0, 19.5, 270, 0, v['alt'], 0.15))
        self.send(self.mav.sys_status_encode(0, 0, 0, 0, 11800, -1, -1, 0, 0, 0, 0, 0, 0))
        self.k += 1

    def _run(self) -> None:
        next_tel = next_hb = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if self.heartbeat_on and now >= next_hb:
                self.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC,
                                                    0, 0, mavlink.MAV_STATE_ACTIVE))
                self.last_heartbeat_sent = now
                self.heartbeats_sent += 1
                next_hb = now + 1.0
            if self.telemetry_on and now >= next_tel:
                self.telemetry()
                next_tel = now + self.period_s
            try:
                data = self.sock.recv(65536)
            except (socket.timeout, BlockingIOError):
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            for m in self.rx.parse_buffer(data) or []:
                t = m.get_type()
                with self._lock:
                    self.received[t].append((time.monotonic(), m))
                if t == 'COMMAND_LONG' and self.ack_result is not None:
                    self.send(self.mav.command_ack_encode(m.command, self.ack_result, 0, 0, 255, 190))

    def messages(self, mtype: str):
        with self._lock:
            return list(self.received[mtype])

    def attitude_sent(self, ms: int):
        with self._lock:
            return self.sent_attitude.get(ms)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.sock.close()
