"""The driver's own pulse rules: each servo channel's pulse limits and the launch overdrive window, the
clamped pulse for a drive voltage and the pulse slew limit. The formulas themselves (Phidgets, R/C pulse)
are kite_model's. Plain Python (no rclpy): the phidget and sim backends and the driver core share it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

from kite_model.rc_pulse import NEUTRAL_US, pulse_from_voltage


@dataclass(frozen=True)
class ChannelLimits:
    """Pulse limits of one servo channel, us; overdrive widens them for a bounded launch window."""
    min_us: float
    max_us: float
    overdrive_min_us: Optional[float] = None
    overdrive_max_us: Optional[float] = None

    def __post_init__(self):
        lo, hi = self.bounds(overdrive=True)
        if not (1000.0 <= lo <= self.min_us < NEUTRAL_US < self.max_us <= hi <= 2000.0):
            raise ValueError(f'channel limits must satisfy 1000 <= overdrive_min <= min < 1500 < max <= '
                             f'overdrive_max <= 2000 us, got {self}')

    @property
    def has_overdrive(self) -> bool:
        return self.overdrive_min_us is not None or self.overdrive_max_us is not None

    def bounds(self, overdrive: bool = False) -> Tuple[float, float]:
        if not overdrive:
            return self.min_us, self.max_us
        lo = self.min_us if self.overdrive_min_us is None else self.overdrive_min_us
        hi = self.max_us if self.overdrive_max_us is None else self.overdrive_max_us
        return lo, hi


MAIN_LIMITS = ChannelLimits(1000.0, 2000.0)                    # 24 V main drive (thesis 8.7)
STORAGE_LIMITS = ChannelLimits(1250.0, 1750.0, 1000.0, 2000.0)  # +-12 V of 24 V; launch overdrive +-24 V


class OverdriveWindow:
    """A bounded window in which a channel may use its overdrive limits (launch, Figure 10.3).

    It opens when a demand needs more than the normal limits, closes when the demand is back inside
    them or after max_s, and cannot reopen for cooldown_s after closing. Each opening and closing
    is returned as a log line.
    """

    def __init__(self, max_s: float = 1.5, cooldown_s: float = 5.0):
        self.max_s, self.cooldown_s = max_s, cooldown_s
        self.opened_at: Optional[float] = None
        self.closed_at: Optional[float] = None
        self.expired = False

    @property
    def open(self) -> bool:
        return self.opened_at is not None

    def update(self, t: float, wants_overdrive: bool) -> Optional[str]:
        if self.open:
            if not wants_overdrive:
                return self._close(t, 'demand back within the normal limits')
            if t - self.opened_at > self.max_s:
                self.expired = True
                return self._close(t, f'window of {self.max_s:g} s used up')
            return None
        if wants_overdrive and not self.expired and (self.closed_at is None or t - self.closed_at >= self.cooldown_s):
            self.opened_at = t
            return f'storage overdrive window opened at t={t:.3f} s (at most {self.max_s:g} s)'
        if not wants_overdrive:
            self.expired = False
        return None

    def _close(self, t: float, why: str) -> str:
        held = t - self.opened_at
        self.opened_at, self.closed_at = None, t
        return f'storage overdrive window closed after {held:.3f} s: {why}'

    def reset(self) -> None:
        self.opened_at = self.closed_at = None
        self.expired = False


def limited_pulse(voltage_v: float, battery_v: float, limits: ChannelLimits,
                  overdrive: bool = False) -> Tuple[float, bool]:
    """pulse_from_voltage clamped to a channel's normal or overdrive limits."""
    lo, hi = limits.bounds(overdrive)
    return pulse_from_voltage(voltage_v, battery_v, lo, hi)


def slew(previous_us: float, target_us: float, max_step_us: float) -> float:
    """Move from previous towards target by at most max_step_us (pulse slew limit)."""
    step = min(max(target_us - previous_us, -max_step_us), max_step_us)
    return previous_us + step
