"""The reel-out governor, AUTO's and ADAPTIVE's alike: a learned pitch trim that keeps the reel-out inside
what the drive can brake and what the tether may carry.

The winch's share of a strong pull is limits.py's current cap (Table 7.5's 150 N). But the drive brakes only
below the speed at which its back emf reaches the battery (eq 3.25: K_e k v - R |i| = V_battery); a glider
pulling harder runs the drum past it and the current, and so the tension, is no longer controlled. Only the
glider's pitch can then bring the pull down (thesis 4.4: "the elevator is used for controlling the pitch and
hence tether tension"). The trim lowers the ceiling of the reel-out pitch (the law's reel-out set-point plus
the trim) while the reel-out speed is above envelope.voltage_fraction of that speed or the estimated tension
above its bound (envelope.tension_high_n less envelope.tension_margin_sigmas of the reel-out tension's spread;
low-passed faster than the glider's pitch responds), and recovers, in proportion
to the margin, only while the ceiling holds the pitch down (below it the pitch says nothing about the bounds);
it is kept from cycle to cycle, so that a strong wind's first reel-out teaches the next ones, and its ceiling
holds into the reel-in until the law's pitch comes below it. A ceiling, not an offset: the pitch-up out of a
reel-in is the law's, untouched below it. AUTO has it with envelope.enabled; ADAPTIVE with
adaptive.tension_max_n (on by default).
"""
from __future__ import annotations

from typing import Optional, Tuple

from kite_control.control.settings import EnvelopeSettings
from kite_control.control.tension_spread import TensionSpread
from kite_control.estimation.base import StateEstimate
from kite_model.contract import LIMIT_ENVELOPE
from kite_model.winch_settings import WinchSettings

SHOWN_RAD = 0.01         # a trim beyond this is reported (LIMIT_ENVELOPE)
EXCESS_TAU_S = 0.1       # low-pass of the excess: faster than the glider's pitch response


class Envelope:
    def __init__(self, settings: EnvelopeSettings, winch: WinchSettings):
        self.s, self.winch = settings, winch
        self.trim_rad: Optional[float] = None     # None until the first governed reel-out
        self.excess_lp = -1.0
        self.reason = ''
        self.carried_rad: Optional[float] = None   # the last reel-out's ceiling, held into the turn
        self.spread = TensionSpread()               # the reel-out tension's own swings (turbulence)
        self.tension_max_n = 0.0                    # ADAPTIVE's own bound (adaptive.tension_max_n), 0: none
        self._reeling_out = False

    def tension_bound_n(self) -> float:
        """envelope.tension_high_n (never above ADAPTIVE's own bound) less the learned spread's margin: in
        turbulence the swings above the mean are what passes Table 7.5's 150 N."""
        s = self.s
        high = min(s.tension_high_n, self.tension_max_n) if self.tension_max_n > 0.0 else s.tension_high_n
        return max(0.5 * high, high - s.tension_margin_sigmas * self.spread.spread_n)

    def drive_speed_mps(self, st: StateEstimate) -> float:
        """The fastest reel-out the drive still brakes at its present current (eq 3.25), m/s."""
        w = self.winch
        v_bat = st.battery_voltage_v if st.battery_voltage_v > 1.0 else 24.0
        return (v_bat + w.resistance_ohm * abs(st.main_current_a)) / (w.k_e_vs_per_rad * w.winch_ratio_per_m)

    def excess(self, st: StateEstimate) -> float:
        """The worse of speed and tension beyond their bounds, as a fraction of the bound (<= 0: inside)."""
        s = self.s
        v_gov = s.voltage_fraction * self.drive_speed_mps(st)
        return max(st.cable_speed_mps / v_gov - 1.0, st.tension_n / self.tension_bound_n() - 1.0)

    def pitch(self, pitch_law: float, reel_out_pitch: Optional[float], st: Optional[StateEstimate],
              dt: float, tension_max_n: float = 0.0) -> Tuple[float, int]:
        """(the pitch set-point to send, LIMIT_* flags). reel_out_pitch: the law's reel-out set-point while
        reeling out and governed, else None; st: a fresh estimate or None (the trim is then held);
        tension_max_n: ADAPTIVE's own bound, which the tension bound never exceeds (0: none)."""
        s = self.s
        self.tension_max_n = tension_max_n
        if reel_out_pitch is None:
            self._reeling_out = False
            return self._carry(pitch_law)
        if not self._reeling_out:
            self._reeling_out = True
            self.spread.start()
        if self.trim_rad is None:
            # the first reel-out in an unknown wind starts from the pitch the glider has and learns up
            self.trim_rad = min(0.0, max(s.trim_min_rad, pitch_law - reel_out_pitch))
        if st is not None and st.valid:
            self._learn(st, dt, pitch_law - reel_out_pitch)
        ceiling = max(s.pitch_min_rad, reel_out_pitch + self.trim_rad)
        self.carried_rad = ceiling if self.trim_rad < -SHOWN_RAD else None
        if pitch_law <= ceiling:
            return pitch_law, 0
        return ceiling, LIMIT_ENVELOPE if self.trim_rad < -SHOWN_RAD else 0

    def _carry(self, pitch_law: float) -> Tuple[float, int]:
        """Out of a reel-out the ceiling holds until the law's pitch first comes below it: a reel-in that starts
        by braking at the reel-out pitch would otherwise pitch the glider back up into the pull it was trimmed
        against."""
        if self.carried_rad is None or pitch_law <= self.carried_rad:
            self.carried_rad = None
            return pitch_law, 0
        return self.carried_rad, LIMIT_ENVELOPE

    def _learn(self, st: StateEstimate, dt: float, law_offset_rad: float) -> None:
        """law_offset_rad: the law's pitch less its reel-out set-point (below 0 while it slews up)."""
        s = self.s
        self.spread.update(st.tension_n, dt)
        self.excess_lp += (self.excess(st) - self.excess_lp) * min(1.0, dt / EXCESS_TAU_S)
        e = self.excess_lp
        if e > 0.0:
            # the ceiling comes down from where the pitch is, not from a set-point the pitch has not reached
            self.trim_rad = min(self.trim_rad, max(law_offset_rad, s.trim_min_rad))
            self.trim_rad -= s.trim_down_rad_per_s * min(1.0, e / s.excess_full) * dt
            self.trim_rad = max(s.trim_min_rad, self.trim_rad)
            self.reason = (f'reel-out {st.cable_speed_mps:.1f} m/s (the drive brakes to '
                           f'{self.drive_speed_mps(st):.1f}), tension {st.tension_n:.0f} N (bound '
                           f'{self.tension_bound_n():.0f}): pitch trimmed {self.trim_rad * 57.29578:.1f} deg')
        elif law_offset_rad >= self.trim_rad:
            # recover only while the ceiling holds the pitch: below it the pitch says nothing about the bound
            self.trim_rad = min(0.0, self.trim_rad + s.trim_recover_rad_per_s * min(1.0, -e / s.excess_full) * dt)
