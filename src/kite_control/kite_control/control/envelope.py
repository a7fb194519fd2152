"""The reel-out governor, AUTO's and ADAPTIVE's alike: a learned pitch trim that keeps the reel-out inside
what the drive can brake and what the tether may carry.

The winch's share of a strong pull is limits.py's current cap (Table 7.5's 150 N). But the drive brakes only
below the speed at which its back emf reaches the battery (eq 3.25: K_e k v - R |i| = V_battery); a glider
pulling harder runs the drum past it and the current, and so the tension, is no longer controlled. Only the
glider's pitch can then bring the pull down (thesis 4.4: "the elevator is used for controlling the pitch and
hence tether tension"). The trim lowers the ceiling of the reel-out pitch (the law's reel-out set-point plus
the trim) while the reel-out speed is above envelope.voltage_fraction of that speed or the estimated tension
above envelope.tension_high_n (both low-passed: a turn's transient is the current cap's), and recovers slowly
once both are well inside; it is kept from cycle to cycle, so that a strong wind's first reel-out teaches the
next ones. A ceiling, not an offset: the pitch-up out of a reel-in is the law's, untouched below it.
"""
from __future__ import annotations

from typing import Optional, Tuple

from kite_control.control.settings import EnvelopeSettings
from kite_control.estimation.base import StateEstimate
from kite_model.contract import LIMIT_ENVELOPE
from kite_model.winch_settings import WinchSettings

RECOVER_BELOW = 0.9      # the trim recovers only with speed and tension below this share of their bounds
SHOWN_RAD = 0.01         # a trim beyond this is reported (LIMIT_ENVELOPE)
EXCESS_TAU_S = 1.0       # low-pass of the excess


class Envelope:
    def __init__(self, settings: EnvelopeSettings, winch: WinchSettings):
        self.s, self.winch = settings, winch
        self.trim_rad = 0.0
        self.excess_lp = -1.0
        self.reason = ''

    def drive_speed_mps(self, st: StateEstimate) -> float:
        """The fastest reel-out the drive still brakes at its present current (eq 3.25), m/s."""
        w = self.winch
        v_bat = st.battery_voltage_v if st.battery_voltage_v > 1.0 else 24.0
        return (v_bat + w.resistance_ohm * abs(st.main_current_a)) / (w.k_e_vs_per_rad * w.winch_ratio_per_m)

    def excess(self, st: StateEstimate) -> float:
        """The worse of speed and tension beyond their bounds, as a fraction of the bound (<= 0: inside)."""
        s = self.s
        v_gov = s.voltage_fraction * self.drive_speed_mps(st)
        return max(st.cable_speed_mps / v_gov - 1.0, st.tension_n / s.tension_high_n - 1.0)

    def pitch(self, pitch_law: float, reel_out_pitch: Optional[float], st: Optional[StateEstimate],
              dt: float) -> Tuple[float, int]:
        """(the pitch set-point to send, LIMIT_* flags). reel_out_pitch: the law's reel-out set-point while
        reeling out, else None; st: a fresh estimate or None (the trim is then held)."""
        s = self.s
        if not s.enabled or reel_out_pitch is None:
            return pitch_law, 0
        if st is not None and st.valid:
            self._learn(st, dt)
        ceiling = max(s.pitch_min_rad, reel_out_pitch + self.trim_rad)
        if pitch_law <= ceiling:
            return pitch_law, 0
        return ceiling, LIMIT_ENVELOPE if self.trim_rad < -SHOWN_RAD else 0

    def _learn(self, st: StateEstimate, dt: float) -> None:
        s = self.s
        self.excess_lp += (self.excess(st) - self.excess_lp) * min(1.0, dt / EXCESS_TAU_S)
        e = self.excess_lp
        if e > 0.0:
            self.trim_rad -= s.trim_down_rad_per_s * min(1.0, e / s.excess_full) * dt
            self.trim_rad = max(s.trim_min_rad, self.trim_rad)
            self.reason = (f'reel-out {st.cable_speed_mps:.1f} m/s (the drive brakes to '
                           f'{self.drive_speed_mps(st):.1f}), tension {st.tension_n:.0f} N (bound '
                           f'{s.tension_high_n:g}): pitch trimmed {self.trim_rad * 57.29578:.1f} deg')
        elif e < RECOVER_BELOW - 1.0:
            self.trim_rad = min(0.0, self.trim_rad + s.trim_recover_rad_per_s * dt)
