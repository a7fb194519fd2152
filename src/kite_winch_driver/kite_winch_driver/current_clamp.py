"""The driver's own main current clamp (plain Python).

Each servo frame's main voltage stays inside the window around the back emf of the newest main current
reading, V_applied - R*i (eq 3.25, quasi-static: L/R ~ 2 ms), that keeps the current under
main_clamp_current_a; the window is also taken at the emf predicted one frame ahead from its rate, and only
tightened by it. The controller's limits keep its command under its 26 A set-point the same way, but on readings
one to three DDS hops old: on a loaded machine 40-100 ms, long enough for a drum the glider reverses at a
reel-in -> reel-out turn to carry the current past the 29 A trip (benchmarks/bench_phase_turns.py --latency-ms).
Here the reading is at most a frame old. Neutral stays neutral: the clamp shapes commands only.
"""
from __future__ import annotations

from typing import Optional, Tuple

from kite_model.back_emf import BackEmf


class CurrentClamp:
    def __init__(self) -> None:
        self.frames = 0                            # frames whose command the clamp changed
        self.back_emf = BackEmf()
        self.emf_ahead_v: Optional[float] = None  # the newest reading's emf predicted lead_s ahead from its rate

    @property
    def emf_v(self) -> Optional[float]:
        return self.back_emf.emf_v

    def reset(self) -> None:
        self.back_emf.reset()
        self.emf_ahead_v = None

    def observe(self, t_s: float, main_current_a: float, applied_v: float, resistance_ohm: float,
                lead_s: float) -> None:
        emf, rate = self.back_emf.observe(t_s, main_current_a, applied_v, resistance_ohm)   # eq 3.25
        self.emf_ahead_v = emf + rate * lead_s

    def clamp(self, main_v: float, limit_a: float, resistance_ohm: float) -> Tuple[float, bool]:
        """(main_v within the window, whether it was changed)."""
        if self.emf_v is None:
            return main_v, False
        r_i = resistance_ohm * limit_a
        emfs = (self.emf_v, self.emf_ahead_v)
        lo, hi = max(emfs) - r_i, min(emfs) + r_i
        if lo <= main_v <= hi:
            return main_v, False
        self.frames += 1
        return min(max(main_v, lo), hi), True
