"""How well a fixed-rate stepping loop keeps its schedule (plain Python, no rclpy).

Each timer call reports the time it was due and the time it actually ran. A call more than
`late_threshold_s` after its due time is late; periods the timer skipped altogether (it runs behind
by more than a period) are missed, and the plant is stepped over them so that simulated time
keeps up with the wall clock. The first call only starts the schedule (its due time is set when
the timer is made, before the node spins). Lateness is kept in a fine histogram, so percentiles
cover the whole run in constant memory.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional

BIN_S = 50e-6          # histogram resolution: 0.05 ms
N_BINS = 4000          # up to 200 ms; later goes in the last bin


@dataclass
class StepVerdict:
    periods: int          # step periods this call covers (1 + missed)
    lateness_s: float
    on_schedule: bool


class StepSchedule:
    def __init__(self, period_s: float, late_threshold_s: float):
        self.period_ns = int(round(period_s * 1e9))
        self.late_threshold_s = late_threshold_s
        self._last_due_ns: Optional[int] = None
        self.calls = 0
        self.on_schedule = 0
        self.late = 0
        self.missed = 0
        self.max_lateness_s = 0.0
        self._hist = [0] * N_BINS

    def record(self, due_ns: int, ran_ns: int) -> StepVerdict:
        if self._last_due_ns is None:  # the schedule starts here, on the timer's grid point just passed
            self._last_due_ns = due_ns + max(0, ran_ns - due_ns) // self.period_ns * self.period_ns
            return StepVerdict(1, 0.0, True)
        periods = max(1, int(round((due_ns - self._last_due_ns) / self.period_ns)))
        self._last_due_ns = due_ns
        lateness = max(0.0, (ran_ns - due_ns) * 1e-9)
        ok = lateness <= self.late_threshold_s
        self.calls += 1
        self.on_schedule += ok
        self.late += not ok
        self.missed += periods - 1
        self.max_lateness_s = max(self.max_lateness_s, lateness)
        self._hist[min(N_BINS - 1, int(lateness / BIN_S))] += 1
        return StepVerdict(periods, lateness, ok)

    @property
    def scheduled(self) -> int:
        """Steps the schedule asked for: every call plus every period skipped."""
        return self.calls + self.missed

    @property
    def on_schedule_fraction(self) -> float:
        return self.on_schedule / self.scheduled if self.scheduled else 1.0

    def percentile_s(self, p: float) -> float:
        """Upper edge of the histogram bin holding the p-th percentile (p in 0..100) of lateness."""
        if not self.calls:
            return 0.0
        rank = p / 100.0 * self.calls
        seen = 0
        for i, n in enumerate(self._hist):
            seen += n
            if seen >= rank and n:
                return (i + 1) * BIN_S
        return N_BINS * BIN_S

    def summary(self) -> Dict[str, float]:
        return {
            'steps_scheduled': self.scheduled,
            'steps_on_schedule': self.on_schedule,
            'steps_late': self.late,
            'steps_missed': self.missed,
            'on_schedule_fraction': round(self.on_schedule_fraction, 6),
            'lateness_p50_ms': round(self.percentile_s(50) * 1e3, 3),
            'lateness_p99_ms': round(self.percentile_s(99) * 1e3, 3),
            'lateness_max_ms': round(self.max_lateness_s * 1e3, 3),
            'late_threshold_ms': round(self.late_threshold_s * 1e3, 3),
        }
