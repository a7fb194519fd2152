"""Drive voltage <-> R/C pulse width of the Sabertooth 2x25 in R/C mode (thesis 8.7, Figure 10.17).

1000 us full reverse, 1500 us stop, 2000 us full forward, as a fraction of the battery voltage; a pulse
above 1500 us drives forward = pay-out (DESIGN.md section 3).
"""
from __future__ import annotations

import math
from typing import Tuple

NEUTRAL_US = 1500.0
HALF_RANGE_US = 500.0      # Sabertooth R/C mode: 1000 us full reverse, 2000 us full forward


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


def duty_from_pulse(pulse_us: float) -> float:
    """The fraction of the battery voltage a pulse asks for, -1..1 (beyond the range: clamped)."""
    return max(-1.0, min(1.0, (pulse_us - NEUTRAL_US) / HALF_RANGE_US))
