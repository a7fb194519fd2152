"""A ground-station peer for the sim's MAVLink emulator: pymavlink over loopback UDP (test helper)."""
from __future__ import annotations

import math
import os
import time
from typing import Callable, List, Optional

os.environ.setdefault('MAVLINK20', '1')
from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set before the import)
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from helpers.procs import free_udp_port  # noqa: F401  (re-exported for the tests here)

IGNORE_RATES_AND_THRUST = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                           | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                           | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
                           | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)


def pitch_quaternion(pitch_rad: float) -> List[float]:
    """[w, x, y, z] of a pure pitch rotation."""
    return [math.cos(pitch_rad / 2.0), 0.0, math.sin(pitch_rad / 2.0), 0.0]


class Gcs:
    """Listens like the bridge (udpin) and answers to whoever sent to it; system 255, component 190."""

    def __init__(self, port: int):
        self.port = port
        self.conn = mavutil.mavlink_connection(f'udpin:127.0.0.1:{port}', source_system=255,
                                               source_component=190, dialect='common')
        self.conn.mav.robust_parsing = True
        self.messages: List = []

    def drain(self) -> List:
        got = []
        while True:
            m = self.conn.recv_match(blocking=False)
            if m is None:
                break
            if m.get_type() != 'BAD_DATA':
                m.rx_wall_s = time.time()  # to match a message with /sim/truth stamps
                got.append(m)
        self.messages += got
        return got

    def of(self, kind: str) -> List:
        return [m for m in self.messages if m.get_type() == kind]

    def wait_for(self, kind: str, timeout_s: float, where: Callable = lambda m: True,
                 step: Optional[Callable[[], None]] = None):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if step:
                step()
            for m in self.drain():
                if m.get_type() == kind and where(m):
                    return m
            time.sleep(0.005)
        return None

    def wait_received(self, n: int, timeout_s: float = 5.0) -> bool:
        """Until n messages have been received in all (the emulator counts what it sent)."""
        deadline = time.monotonic() + timeout_s
        while len(self.messages) < n and time.monotonic() < deadline:
            if not self.drain():
                time.sleep(0.002)
        return len(self.messages) >= n

    def send_pitch(self, pitch_rad: float, type_mask: Optional[int] = None, q: Optional[List[float]] = None) -> None:
        mask = type_mask if type_mask is not None else IGNORE_RATES_AND_THRUST
        self.conn.mav.set_attitude_target_send(0, 1, 1, mask, q or pitch_quaternion(pitch_rad), 0.0, 0.0, 0.0, 0.0)

    def send_servo(self, servo: int, pulse_us: float = 2000.0, target_system: int = 1) -> None:
        self.conn.mav.command_long_send(target_system, 1, mavlink.MAV_CMD_DO_SET_SERVO, 0,
                                        float(servo), pulse_us, 0, 0, 0, 0, 0)

    def send_interval(self, msg_id: int, interval_us: float) -> None:
        self.conn.mav.command_long_send(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                        float(msg_id), interval_us, 0, 0, 0, 0, 0)

    def send_raw(self, data: bytes) -> None:
        self.conn.write(data)

    def close(self) -> None:
        self.conn.close()
