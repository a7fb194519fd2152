"""Rates: the frame ticker towards the page and the command limiter from the page (plain Python)."""
from __future__ import annotations

# Frames to the page: fast enough for plots at >= 10 Hz, slow enough for a laptop on battery.
MIN_FRAME_HZ, MAX_FRAME_HZ = 10.0, 20.0


def frame_period_s(rate_hz: float) -> float:
    """The tick period for a requested frame rate, clamped to 10..20 Hz."""
    return 1.0 / min(MAX_FRAME_HZ, max(MIN_FRAME_HZ, float(rate_hz)))


class TokenBucket:
    """At most `rate_hz` commands per second on average, bursts of `burst`; the e-stop is never limited."""

    def __init__(self, rate_hz: float = 5.0, burst: int = 10):
        self.rate = float(rate_hz)
        self.burst = float(burst)
        self._tokens = float(burst)
        self._t = None

    def allow(self, now_s: float) -> bool:
        if self._t is not None:
            self._tokens = min(self.burst, self._tokens + (now_s - self._t) * self.rate)
        self._t = now_s
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        return False
