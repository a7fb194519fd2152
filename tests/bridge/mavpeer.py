"""Helpers for the bridge tests: encode frames as the autopilot (system 1, component 1) would."""
from __future__ import annotations

from kite_control.mavlink import mavlink


class Wire:
    """Packs messages into bytes (nothing is sent)."""

    def __init__(self, system: int = 1, component: int = 1):
        self.mav = mavlink.MAVLink(None, system, component)

    def pack(self, msg) -> bytes:
        buf = bytes(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def attitude(self, k: int, roll=0.1, pitch=0.2, yaw=0.3, p=0.01, q=0.02, r=0.03) -> bytes:
        return self.pack(self.mav.attitude_encode(k, roll, pitch, yaw, p, q, r))

    def heartbeat(self, mav_type=mavlink.MAV_TYPE_FIXED_WING) -> bytes:
        return self.pack(self.mav.heartbeat_encode(mav_type, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
                                                   mavlink.MAV_STATE_ACTIVE))


def decode_all(data: bytes):
    rx = mavlink.MAVLink(None)
    rx.robust_parsing = True
    return [m for m in (rx.parse_buffer(data) or []) if m.get_type() != 'BAD_DATA']
