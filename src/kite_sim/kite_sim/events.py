"""Discrete events of the plant, flagged (SimTruth EVENT_* bits), never silently integrated through.

- on ground: before launch the glider rests on the ground at the end of the laid-out tether; it lifts
  off when its lift exceeds its weight (then `launched` is set).
- slack: the coupled winch/tether solution would need a negative tension; the tether model is invalid
  there, so the tension is clamped at 0, the two bodies move apart, and the flag stays set until the
  tether is taut again.
- stall: apparent wind below 15 m/s, where the thesis's aero model (clamped to 15-50 m/s) stops being valid.
- crash: altitude <= 0 after launch; the glider is frozen where it hit.
- released: the cable was released from the glider (or broke); the tether is detached for good.
"""
from __future__ import annotations

from kite_model.contract import EVENT_CRASH, EVENT_ON_GROUND, EVENT_RELEASED, EVENT_SLACK, EVENT_STALL

NAMES = {EVENT_SLACK: 'slack', EVENT_STALL: 'stall', EVENT_CRASH: 'crash', EVENT_RELEASED: 'released',
         EVENT_ON_GROUND: 'on_ground'}

STALL_AIRSPEED_MPS = 15.0


def describe(bits: int) -> str:
    names = [n for b, n in NAMES.items() if bits & b]
    return ','.join(names) if names else 'none'


class EventLog:
    """Active bits now, plus a history of (t, bit, on) transitions for tests and reports."""

    def __init__(self):
        self.bits = 0
        self.history = []

    def set(self, t_s: float, bit: int, on: bool) -> None:
        if on and not self.bits & bit:
            self.bits |= bit
            self.history.append((t_s, bit, True))
        elif not on and self.bits & bit:
            self.bits &= ~bit
            self.history.append((t_s, bit, False))

    def ever(self, bit: int) -> bool:
        return any(b == bit and on for _, b, on in self.history)
