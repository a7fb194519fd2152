"""The main motor's back emf from each raw reading: V_applied - R*i (eq 3.25, quasi-static: L/R ~ 2 ms), and
its rate over the last 50 ms. It does not wait for the encoder's speed estimate; the controller's fast current
guard (kite_control limits.py) and the driver's current clamp (kite_winch_driver current_clamp.py) judge by it.
Plain Python."""
from __future__ import annotations

from collections import deque
from typing import Optional, Tuple

STEP_V = 1.0          # a reading right after an applied-voltage step this large still shows the voltage before it
RATE_WINDOW_S = 0.05  # the rate over this long (a reading's +-0.1 V of noise: +-4 V/s)


class BackEmf:
    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.emf_v: Optional[float] = None        # of the newest reading
        self.rate_v_per_s = 0.0
        self._applied_v: Optional[float] = None   # the voltage applied at the reading before
        self._emfs: deque = deque()                # (t, emf) over RATE_WINDOW_S

    def observe(self, t_s: float, main_current_a: float, applied_v: float,
                resistance_ohm: float) -> Tuple[float, float]:
        """(emf, its rate) after one reading; the driver reports a new voltage before the motor has it."""
        before, self._applied_v = self._applied_v, applied_v
        v = before if before is not None and abs(applied_v - before) > STEP_V else applied_v
        emf = v - resistance_ohm * main_current_a     # eq 3.25
        self._emfs.append((t_s, emf))
        while t_s - self._emfs[0][0] > RATE_WINDOW_S:
            self._emfs.popleft()
        t0, e0 = self._emfs[0]
        self.emf_v = emf
        self.rate_v_per_s = (emf - e0) / (t_s - t0) if t_s - t0 >= 0.5 * RATE_WINDOW_S else 0.0
        return emf, self.rate_v_per_s
