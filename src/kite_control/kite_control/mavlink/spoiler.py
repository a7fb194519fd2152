"""Spoiler set-point -> MAV_CMD_DO_SET_ACTUATOR, sent with the pitch stream (plain Python).

The controller's spoiler fraction (0 retracted - 1 full, thesis 5.3) goes to the autopilot's actuator
`actuator` (1-6) of a COMMAND_LONG; the other five are NaN, "no change" in MAVLink. A command goes out
when the value has moved by min_change, and again every refresh_s, so one lost datagram is repaired
within a second. DO_SET_ACTUATOR is not DO_SET_SERVO: its acks never answer the cable release's wait.
"""
from __future__ import annotations

import math
from typing import Optional

from kite_control.mavlink import mavlink


def actuator_command(fraction: float, actuator: int, target_system: int, target_component: int):
    params = [math.nan] * 7
    params[actuator - 1] = fraction
    return mavlink.MAVLink_command_long_message(target_system, target_component, mavlink.MAV_CMD_DO_SET_ACTUATOR,
                                                0, *params)


class SpoilerSender:
    def __init__(self, min_change: float = 0.01, refresh_s: float = 1.0):
        self.min_change, self.refresh_s = min_change, refresh_s
        self.fraction: Optional[float] = None
        self._sent: Optional[float] = None
        self._sent_s = -math.inf
        self.sent = 0

    def update(self, fraction: float) -> Optional[str]:
        """A new set-point from the controller; returns why it was refused, or None."""
        if not (math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
            return f'spoiler set-point {fraction!r} refused: must be within 0-1'
        self.fraction = fraction
        return None

    def due(self, now_s: float) -> Optional[float]:
        """The fraction to send now, or None (nothing new and not yet time to repeat)."""
        if self.fraction is None:
            return None
        moved = self._sent is None or abs(self.fraction - self._sent) >= self.min_change
        if not moved and now_s - self._sent_s < self.refresh_s:
            return None
        self._sent, self._sent_s = self.fraction, now_s
        self.sent += 1
        return self.fraction
