"""How much the reel-in tension wanders: its standard deviation about a running mean (plain Python).

ADAPTIVE's reel-in holds a low tension target with the pitch trim; in turbulence (thesis 6.9) the tension
swings about its mean by as much as the target itself, and every swing below zero is slack. The spread,
learned from the reel-ins and kept from cycle to cycle (it belongs to the wind, not to one reel-in), lets
the target keep that many standard deviations of margin above zero.
"""
from __future__ import annotations

import math
from typing import Optional

MEAN_TAU_S = 1.0       # the running mean: the trim's own slow motion is not spread
SPREAD_TAU_S = 10.0    # the variance: a few reel-in seconds of several cycles, a property of the wind
SETTLE_S = 2.0         # each reel-in's first seconds carry the brake's tension fall, not the wind's


class TensionSpread:
    def __init__(self):
        self.var_n2 = 0.0
        self._mean: Optional[float] = None
        self._since_s = 0.0

    def start(self) -> None:
        """A new reel-in: the mean starts again, the learned spread is kept."""
        self._mean, self._since_s = None, 0.0

    def update(self, tension_n: float, dt_s: float) -> None:
        """One reel-in tension sample."""
        self._since_s += dt_s
        if self._mean is None or self._since_s < SETTLE_S:
            self._mean = tension_n
            return
        self._mean += (tension_n - self._mean) * min(1.0, dt_s / MEAN_TAU_S)
        d = tension_n - self._mean   # the raw estimate: the swings that go slack last 20-300 ms
        self.var_n2 += (d * d - self.var_n2) * min(1.0, dt_s / SPREAD_TAU_S)

    @property
    def spread_n(self) -> float:
        return math.sqrt(self.var_n2)
