"""WINCH_STATUS (id 9005) from the estimator's WinchState, so a ground station sees the winch (plain Python)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from kite_control.mavlink import mavlink

G0 = 9.80665  # m/s^2: MAVLink's tension is in kg (force / standard gravity)
TEMPERATURE_UNKNOWN = 32767  # INT16_MAX
MOVING_SPEED_MPS = 0.05


@dataclass
class WinchSnapshot:
    """What WINCH_STATUS carries, taken from kite_interfaces/WinchState."""
    cable_length_m: float
    cable_speed_mps: float       # + pay-out (MAVLink: positive when releasing line)
    tension_n: float
    battery_voltage_v: float
    main_current_a: float
    valid: bool = True


def winch_status_message(w: WinchSnapshot, time_usec: int):
    status = 0
    if w.valid:
        status |= mavlink.MAV_WINCH_STATUS_HEALTHY
    if abs(w.cable_speed_mps) > MOVING_SPEED_MPS:
        status |= mavlink.MAV_WINCH_STATUS_MOVING
    tension_kg = max(w.tension_n, 0.0) / G0 if math.isfinite(w.tension_n) else math.nan
    return mavlink.MAVLink_winch_status_message(time_usec, w.cable_length_m, w.cable_speed_mps, tension_kg,
                                                w.battery_voltage_v, w.main_current_a, TEMPERATURE_UNKNOWN,
                                                status)


class WinchStatusSender:
    """Sends the latest snapshot at rate_hz; nothing if no WinchState arrived within stale_after_s."""

    def __init__(self, rate_hz: float = 2.0, stale_after_s: float = 2.0):
        self.period_s = 1.0 / rate_hz
        self.stale_after_s = stale_after_s
        self.latest: WinchSnapshot = None
        self._received_s = None
        self._next_send_s = 0.0
        self.sent = 0

    def update(self, snapshot: WinchSnapshot, now_s: float) -> None:
        self.latest, self._received_s = snapshot, now_s

    def due(self, now_s: float):
        if self.latest is None or now_s - self._received_s > self.stale_after_s or now_s < self._next_send_s:
            return None
        nxt = self._next_send_s + self.period_s
        # keep the schedule; after a late start or a stale spell the next slot is a period away, not now again
        self._next_send_s = nxt if nxt > now_s else now_s + self.period_s
        self.sent += 1
        return self.latest
