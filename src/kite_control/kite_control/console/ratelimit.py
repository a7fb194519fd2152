"""Rates: the frame ticker towards the page, the command limiter per client and the cap on open pages
(plain Python)."""
from __future__ import annotations

from typing import Dict, Optional

# Frames to the page: fast enough for plots at >= 10 Hz, slow enough for a laptop on battery.
MIN_FRAME_HZ, MAX_FRAME_HZ = 10.0, 20.0


def frame_period_s(rate_hz: float) -> float:
    """The tick period for a requested frame rate, clamped to 10..20 Hz."""
    return 1.0 / min(MAX_FRAME_HZ, max(MIN_FRAME_HZ, float(rate_hz)))


class TokenBucket:
    """At most `rate_hz` commands (or frames) per second on average, bursts of `burst`; the e-stop is never
    limited."""

    def __init__(self, rate_hz: float = 5.0, burst: float = 10):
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

    def wait_s(self, now_s: float) -> float:
        """How long until allow() would say yes (0: now); takes nothing."""
        tokens = self.burst if self._t is None else min(self.burst, self._tokens + (now_s - self._t) * self.rate)
        return max(0.0, (1.0 - tokens) / self.rate)

    def full(self, now_s: float) -> bool:
        """Refilled to the burst by now: the same as a fresh bucket."""
        return self._t is None or self._tokens + (now_s - self._t) * self.rate >= self.burst


class ClientBuckets:
    """One TokenBucket per client address, shared by all its sockets: opening more pages buys no more commands."""

    def __init__(self, rate_hz: float = 5.0, burst: int = 10, max_clients: int = 256):
        self.rate_hz, self.burst, self.max_clients = float(rate_hz), burst, max_clients
        self._buckets: Dict[str, TokenBucket] = {}

    def allow(self, address: str, now_s: float) -> bool:
        bucket = self._buckets.get(address)
        if bucket is None:
            if len(self._buckets) >= self.max_clients:
                self._drop_refilled(now_s)
            bucket = self._buckets[address] = TokenBucket(self.rate_hz, self.burst)
        return bucket.allow(now_s)

    def _drop_refilled(self, now_s: float) -> None:
        """Forget addresses whose bucket has refilled (a full bucket is the same as a new one)."""
        for address, b in list(self._buckets.items()):
            if b.full(now_s):
                del self._buckets[address]


# Pages open at once: a field laptop and a few tablets; beyond that it is a client gone wrong or an attack.
MAX_PAGES, MAX_PAGES_PER_CLIENT = 16, 4


class ConnectionCap:
    """Open WebSockets, counted in total and per client address."""

    def __init__(self, total: int = MAX_PAGES, per_client: int = MAX_PAGES_PER_CLIENT):
        self.total, self.per_client = total, per_client
        self._open: Dict[str, int] = {}

    def refusal(self, address: str) -> Optional[str]:
        """Why one more connection from `address` is refused now, or None."""
        if sum(self._open.values()) >= self.total:
            return f'too many pages open: at most {self.total}'
        if self._open.get(address, 0) >= self.per_client:
            return f'too many pages open from {address}: at most {self.per_client}'
        return None

    def opened(self, address: str) -> None:
        self._open[address] = self._open.get(address, 0) + 1

    def closed(self, address: str) -> None:
        n = self._open.get(address, 0) - 1
        if n > 0:
            self._open[address] = n
        else:
            self._open.pop(address, None)
