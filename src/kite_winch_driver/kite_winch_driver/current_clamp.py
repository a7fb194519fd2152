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

from collections import deque
from typing import Optional, Tuple

STEP_V = 1.0          # a reading right after an applied-voltage step this large still shows the voltage before it
RATE_WINDOW_S = 0.05  # the emf's rate over this long (a reading's noise, +-0.05 V, is +-1 V/s here)


class CurrentClamp:
    def __init__(self) -> None:
        self.frames = 0                            # frames whose command the clamp changed
        self.reset()

    def reset(self) -> None:
        self.emf_v: Optional[float] = None        # back emf of the newest main current reading
        self.emf_ahead_v: Optional[float] = None  # and predicted lead_s ahead from its rate
        self._applied_v: Optional[float] = None   # the voltage applied at the reading before
        self._emfs: deque = deque()                # (t, emf) over RATE_WINDOW_S

    def observe(self, t_s: float, main_current_a: float, applied_v: float, resistance_ohm: float,
                lead_s: float) -> None:
        before, self._applied_v = self._applied_v, applied_v
        v = before if before is not None and abs(applied_v - before) > STEP_V else applied_v
        emf = v - resistance_ohm * main_current_a     # eq 3.25
        self._emfs.append((t_s, emf))
        while t_s - self._emfs[0][0] > RATE_WINDOW_S:
            self._emfs.popleft()
        t0, e0 = self._emfs[0]
        rate = (emf - e0) / (t_s - t0) if t_s - t0 >= 0.5 * RATE_WINDOW_S else 0.0
        self.emf_v, self.emf_ahead_v = emf, emf + rate * lead_s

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
