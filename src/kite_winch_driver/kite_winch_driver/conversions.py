"""Phidget sensor formulas, encoder counts to cable length, and drive voltage <-> R/C pulse width.

Plain Python (no rclpy): the phidget and sim backends and the driver core share this one module.
Sign convention (DESIGN.md section 3): voltage and current positive in the pay-out direction; a
pulse above 1500 us drives the Sabertooth forward = pay-out.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

NEUTRAL_US = 1500.0
HALF_RANGE_US = 500.0      # Sabertooth R/C mode: 1000 us full reverse, 2000 us full forward
COUNTS_PER_REV = 4096      # 1024-cycle quadrature encoder on the main motor shaft (thesis 8.7)

# Phidget 1122 30 A current sensor, DC (Phidget data sheet, thesis Appendix 1)
_1122_GAIN = 0.0132        # voltage ratio per A
_1122_OFFSET_A = 37.8787
# Phidget 1135 precision voltage sensor (data sheet)
_1135_ZERO_V = 2.5
_1135_GAIN = 0.0681        # sensor volts per battery volt


def current_from_1122_ratio(ratio: float) -> float:
    """Current through a 1122 sensor (DC), A: A = ratio / 0.0132 - 37.8787."""
    return ratio / _1122_GAIN - _1122_OFFSET_A


def ratio_from_1122_current(current_a: float) -> float:
    """Inverse of current_from_1122_ratio (what the sim and tests publish)."""
    return (current_a + _1122_OFFSET_A) * _1122_GAIN


def voltage_from_1135(sensor_v: float) -> float:
    """Voltage across a 1135 sensor, V: V = (volts - 2.5) / 0.0681."""
    return (sensor_v - _1135_ZERO_V) / _1135_GAIN


def sensor_v_from_1135_voltage(voltage_v: float) -> float:
    """Inverse of voltage_from_1135."""
    return voltage_v * _1135_GAIN + _1135_ZERO_V


def motor_angle_from_counts(counts: int, counts_per_rev: int = COUNTS_PER_REV) -> float:
    """Main motor shaft angle, rad, + pay-out."""
    return 2.0 * math.pi * counts / counts_per_rev


def cable_length_from_counts(counts: int, gear_ratio: float, capstan_radius_m: float,
                             counts_per_rev: int = COUNTS_PER_REV) -> float:
    """Cable paid out since count 0, m: l = theta_motor / k with k = GR / CR (eq 3.23)."""
    if gear_ratio <= 0 or capstan_radius_m <= 0 or counts_per_rev <= 0:
        raise ValueError(f'gear_ratio ({gear_ratio}), capstan_radius_m ({capstan_radius_m}) and '
                         f'counts_per_rev ({counts_per_rev}) must be positive')
    return motor_angle_from_counts(counts, counts_per_rev) * capstan_radius_m / gear_ratio


def _check_battery(battery_v: float) -> None:
    if not (math.isfinite(battery_v) and battery_v > 0.0):
        raise ValueError(f'battery voltage {battery_v!r} V is not a positive number: cannot scale the pulse')


def pulse_from_voltage(voltage_v: float, battery_v: float, min_us: float = 1000.0,
                       max_us: float = 2000.0) -> Tuple[float, bool]:
    """Pulse width for a drive voltage with the measured battery voltage (thesis Figure 10.17).

    The Sabertooth applies (pulse - 1500) / 500 of the battery voltage, so the demand is divided by
    the measured battery voltage ("corrected applied voltage"). Returns (pulse_us, saturated): the
    pulse is clamped to [min_us, max_us] and saturated says the demand could not be met.
    """
    _check_battery(battery_v)
    if not math.isfinite(voltage_v):
        raise ValueError(f'drive voltage demand {voltage_v!r} V is not a number')
    pulse = NEUTRAL_US + HALF_RANGE_US * voltage_v / battery_v
    clamped = min(max(pulse, min_us), max_us)
    return clamped, clamped != pulse


def voltage_from_pulse(pulse_us: float, battery_v: float) -> float:
    """Voltage the Sabertooth applies for a pulse width, V (Figure 10.17)."""
    return (pulse_us - NEUTRAL_US) / HALF_RANGE_US * battery_v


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
