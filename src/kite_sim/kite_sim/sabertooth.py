"""Sabertooth 2x25 motor driver in R/C mode: pulse width -> fraction of battery voltage, current limit,
regeneration and the R/C timeout failsafe (DESIGN.md section 4, thesis 8.7 and Figure 10.17).

1000 us = full reverse (-V_b), 1500 us = stop, 2000 us = full forward (+V_b), linear between. The
driver is regenerative: current flowing back raises the battery's charge (the PWM bridge is taken as
ideal, so battery current = duty * motor current). Current limiting: 50 A peak per channel, falling to
25 A continuous once a heat budget (peak current for about 2 s, assumed) is spent. When pulses stop the
last output is held for rc_timeout_s, then the channel goes to 0 V (stop).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from kite_model.rc_pulse import duty_from_pulse

MIN_US, MAX_US = 1000.0, 2000.0


@dataclass(frozen=True)
class SabertoothParams:
    cont_a: float = 25.0
    peak_a: float = 50.0
    peak_budget_s: float = 2.0      # seconds at peak before the limit falls to cont_a (assumed)
    rc_timeout_s: float = 0.1       # R/C signal-loss failsafe delay (assumed)


def check_pulse(name: str, pulse_us: Optional[float]) -> Optional[float]:
    if pulse_us is None:
        return None
    try:
        p = float(pulse_us)
    except (TypeError, ValueError):
        raise ValueError(f'{name} pulse {pulse_us!r} is not a number (us, 1000..2000)') from None
    if not math.isfinite(p):
        raise ValueError(f'{name} pulse {pulse_us!r} is not finite (us, 1000..2000)')
    return p


class Channel:
    """One Sabertooth output channel: pulse in, duty out, current limit with a heat budget."""

    def __init__(self, params: SabertoothParams):
        self.p = params
        self.pulse_us: Optional[float] = None   # last pulse received (None: never)
        self.lost_at_s: Optional[float] = None  # time pulses stopped
        self.heat_s = 0.0                        # spent peak budget, s

    def set_pulse(self, t_s: float, pulse_us: Optional[float]) -> None:
        if pulse_us is None:
            if self.lost_at_s is None:
                self.lost_at_s = t_s
        else:
            self.pulse_us, self.lost_at_s = pulse_us, None

    def duty(self, t_s: float) -> float:
        if self.pulse_us is None:
            return 0.0
        if self.lost_at_s is not None and t_s - self.lost_at_s >= self.p.rc_timeout_s:
            return 0.0  # R/C timeout failsafe: motors stop
        return duty_from_pulse(self.pulse_us)

    def timed_out(self, t_s: float) -> bool:
        return self.pulse_us is None or (self.lost_at_s is not None
                                         and t_s - self.lost_at_s >= self.p.rc_timeout_s)

    def current_limit_a(self) -> float:
        return self.p.peak_a if self.heat_s < self.p.peak_budget_s else self.p.cont_a

    def update_heat(self, dt_s: float, current_a: float) -> None:
        """I^2-t budget: above cont_a it fills, below it drains; full => limit falls to cont_a."""
        c2, p2 = self.p.cont_a ** 2, self.p.peak_a ** 2
        self.heat_s = max(0.0, self.heat_s + dt_s * (current_a * current_a - c2) / (p2 - c2))


def limit_voltage(voltage_v: float, back_emf_v: float, resistance_ohm: float, limit_a: float) -> float:
    """Voltage the current limiter lets through: it trims the duty so |(V - e) / R| <= limit."""
    hi = back_emf_v + limit_a * resistance_ohm
    lo = back_emf_v - limit_a * resistance_ohm
    return hi if voltage_v > hi else (lo if voltage_v < lo else voltage_v)
