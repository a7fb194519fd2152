"""When the controller computes a command: on the estimate that completes a control period (event-driven,
so a reading does not wait up to a period for an unrelated timer), at control_rate_hz on average, and on a
fallback timer when no estimate comes (the stale-estimate reaction must still run).
"""
from __future__ import annotations

from typing import Optional

EARLY_S = 0.0005          # a reading this close before its due time completes the period (clock jitter)
FALLBACK_PERIODS = 1.5    # without estimates, the timer steps once this many periods have passed


class ControlClock:
    def __init__(self, rate_hz: float):
        self.period_s = 1.0 / rate_hz
        self._due: Optional[float] = None
        self._last_step: Optional[float] = None

    def on_estimate(self, t_s: float) -> bool:
        """An estimate arrived at t_s: whether to step now."""
        if self._due is not None and t_s < self._due - EARLY_S:
            return False
        self._stepped(t_s)
        return True

    def on_timer(self, t_s: float) -> bool:
        """The fallback timer fired at t_s: step only if the estimates stopped driving the loop."""
        if self._last_step is not None and t_s - self._last_step < FALLBACK_PERIODS * self.period_s:
            return False
        self._stepped(t_s)
        return True

    def _stepped(self, t_s: float) -> None:
        self._last_step = t_s
        # the next period from the due time, not from now: the average rate stays control_rate_hz whatever
        # the readings' own rate; a loop that fell a period behind starts afresh from now
        nxt = (self._due if self._due is not None else t_s) + self.period_s
        self._due = nxt if nxt > t_s else t_s + self.period_s
