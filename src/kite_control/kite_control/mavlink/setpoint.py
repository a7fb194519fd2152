"""Pitch set-point -> SET_ATTITUDE_TARGET, streamed while the controller keeps sending (plain Python).

Autopilots drop an attitude target not refreshed within about 1 s (DESIGN.md 7), so the last pitch is
re-sent at rate_hz; when the controller has been silent for stale_after_s the stream stops and the
autopilot falls back to its own behaviour instead of holding a pitch nobody asks for any more.
"""
from __future__ import annotations

import math
from typing import Optional

from kite_control.mavlink import mavlink
from kite_control.mavlink.telemetry import quat_from_euler

# attitude only: ignore the three body rates and thrust
TYPE_MASK = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
             | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
             | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
             | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE)
PITCH_LIMIT_RAD = math.radians(60.0)


def attitude_target(pitch_rad: float, yaw_rad: float, time_boot_ms: int, target_system: int,
                    target_component: int):
    """SET_ATTITUDE_TARGET for wings level at pitch_rad, keeping the heading the glider has (MAVLink
    NED/FRD quaternion, w first), so the set-point asks for pitch only."""
    x, y, z, w = quat_from_euler(0.0, pitch_rad, yaw_rad)
    return mavlink.MAVLink_set_attitude_target_message(time_boot_ms & 0xFFFFFFFF, target_system,
                                                       target_component, TYPE_MASK, [w, x, y, z],
                                                       0.0, 0.0, 0.0, 0.0)


class SetpointStreamer:
    def __init__(self, rate_hz: float = 10.0, stale_after_s: float = 1.0, min_interval_s: float = 0.02):
        self.period_s = 1.0 / rate_hz
        self.min_interval_s = min_interval_s  # one RC servo frame: the autopilot cannot act faster
        self._last_sent_s = -math.inf
        self.stale_after_s = stale_after_s
        self.pitch_rad: Optional[float] = None
        self._received_s: Optional[float] = None
        self._next_send_s = 0.0
        self.sent = 0
        self.refused = 0
        self.last_refusal = ''

    def update(self, pitch_rad: float, now_s: float) -> Optional[str]:
        """A new set-point from the controller; returns why it was refused, or None."""
        if not math.isfinite(pitch_rad) or abs(pitch_rad) > PITCH_LIMIT_RAD:
            self.refused += 1
            self.last_refusal = (f'pitch set-point {pitch_rad!r} rad refused: must be finite and within '
                                 f'+-{PITCH_LIMIT_RAD:.3f} rad')
            return self.last_refusal
        fresh = self._received_s is None or not self.active(now_s)
        changed = pitch_rad != self.pitch_rad
        self.pitch_rad, self._received_s = pitch_rad, now_s
        if fresh:
            self._next_send_s = now_s  # a restarted stream goes out at once
        elif changed:  # a new value need not wait for its slot, but at most one frame per min_interval_s
            self._next_send_s = min(self._next_send_s, self._last_sent_s + self.min_interval_s)
        return None

    def active(self, now_s: float) -> bool:
        return self._received_s is not None and now_s - self._received_s <= self.stale_after_s

    def due(self, now_s: float) -> Optional[float]:
        """The pitch to send now, or None (not due, or the controller has gone quiet)."""
        if not self.active(now_s) or now_s < self._next_send_s:
            return None
        # keep the schedule, but never burst to catch up after a stall
        self._next_send_s = max(self._next_send_s + self.period_s, now_s)
        self._last_sent_s = now_s
        self.sent += 1
        return self.pitch_rad
