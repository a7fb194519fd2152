"""Replay timing (plain Python): publish recorded messages with their original spacing scaled by
1/rate (rate 0: as fast as possible), in recorded order, optionally from an offset into the bag, looping
and driving a clock."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from kite_control.bag.storage import BagMessage


@dataclass
class ReplayStats:
    messages: int = 0
    loops: int = 0
    wall_s: float = 0.0
    bag_span_s: float = 0.0


class Player:
    def __init__(self, publish: Callable[[BagMessage], None], rate: float = 1.0,
                 clock: Optional[Callable[[int], None]] = None, clock_period_s: float = 0.01,
                 now: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
                 keep_going: Callable[[], bool] = lambda: True, start_offset_s: float = 0.0):
        if rate < 0:
            raise ValueError(f'rate {rate} must be >= 0 (0: as fast as possible)')
        if not start_offset_s >= 0:
            raise ValueError(f'start offset {start_offset_s} s must be >= 0')
        self.publish, self.rate, self.clock = publish, rate, clock
        self.start_offset_ns = int(round(start_offset_s * 1e9))
        self.clock_period_s = clock_period_s
        self.now, self.sleep, self.keep_going = now, sleep, keep_going

    def _wait_until(self, target_wall: float, bag_t0_ns: int, wall0: float) -> None:
        while self.keep_going():
            left = target_wall - self.now()
            if left <= 0:
                return
            step = min(left, self.clock_period_s if self.clock else left)
            self.sleep(step)
            if self.clock:  # /clock keeps advancing between sparse messages
                elapsed = (self.now() - wall0) * self.rate
                self.clock(bag_t0_ns + int(elapsed * 1e9))

    def play_once(self, messages: Iterable[BagMessage], stats: ReplayStats) -> None:
        wall0, t0, first = self.now(), None, None
        for m in messages:
            if not self.keep_going():
                return
            first = m.log_time_ns if first is None else first
            if m.log_time_ns < first + self.start_offset_ns:  # before the start offset: not played
                continue
            if t0 is None:
                t0 = m.log_time_ns
            offset_s = (m.log_time_ns - t0) * 1e-9
            if self.rate > 0:
                self._wait_until(wall0 + offset_s / self.rate, t0, wall0)
            if self.clock:
                self.clock(m.log_time_ns)
            self.publish(m)
            stats.messages += 1
            stats.bag_span_s = max(stats.bag_span_s, offset_s)

    def play(self, source: Callable[[], Iterable[BagMessage]], loop: bool = False) -> ReplayStats:
        """source() gives a fresh iterator of the bag's messages (called again for each loop)."""
        stats, start = ReplayStats(), self.now()
        while self.keep_going():
            self.play_once(source(), stats)
            stats.loops += 1
            if not loop or stats.messages == 0:
                break
        stats.wall_s = self.now() - start
        return stats
