"""First-order lag 1/(tau s + 1) and lag differentiator s/(tau s + 1) on irregular samples (thesis 10.3.6).

The thesis built these as continuous Simulink blocks; here they are discretised exactly for the
sample times actually seen (the encoder's events are irregular): with `hold='linear'` the input is
taken as piecewise linear between samples (exact for ramps), with `hold='zero'` as held constant
(exact for steps at sample instants).
"""
from __future__ import annotations

import math
from typing import Optional

HOLDS = ('linear', 'zero')


class LagFilter:
    """y' = (x - y) / tau. The first sample initialises the output (no start-up transient)."""

    def __init__(self, tau_s: float, hold: str = 'linear'):
        if not tau_s > 0.0:
            raise ValueError(f'lag filter time constant tau_s = {tau_s!r} must be > 0')
        if hold not in HOLDS:
            raise ValueError(f'lag filter hold = {hold!r} must be one of {HOLDS}')
        self.tau_s = float(tau_s)
        self.hold = hold
        self.reset()

    def reset(self, value: Optional[float] = None) -> None:
        self.y: Optional[float] = value
        self._x_prev: Optional[float] = value

    def update(self, x: float, dt_s: float) -> float:
        if self.y is None:
            self.y, self._x_prev = float(x), float(x)
            return self.y
        if dt_s > 0.0:
            e = math.exp(-dt_s / self.tau_s)
            if self.hold == 'zero':
                self.y = e * self.y + (1.0 - e) * x
            else:
                # exact for x linear over the step: particular solution x(t) - s*tau, s the slope
                slope_tau = (x - self._x_prev) / dt_s * self.tau_s
                self.y = x - slope_tau + (self.y - self._x_prev + slope_tau) * e
        self._x_prev = float(x)
        return self.y


class LagDifferentiator:
    """d = s/(tau s + 1) x = (x - lag(x)) / tau: the derivative seen through a first-order lag."""

    def __init__(self, tau_s: float, hold: str = 'linear'):
        self._lag = LagFilter(tau_s, hold)
        self.d = 0.0

    @property
    def tau_s(self) -> float:
        return self._lag.tau_s

    def reset(self) -> None:
        self._lag.reset()
        self.d = 0.0

    def update(self, x: float, dt_s: float) -> float:
        y = self._lag.update(x, dt_s)
        self.d = (x - y) / self._lag.tau_s
        return self.d
