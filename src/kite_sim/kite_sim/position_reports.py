"""When the simulated 1047 reports its position without an encoder event (plain Python).

The real 1047 gives its position when the driver opens it, and then events only while the drum turns. The sim
cannot know when the driver's subscription matched: an event published before that is lost, and a drum that then
stands still would leave the driver with no position at all (it refuses to drive: the cable length is unknown).
So the seam repeats the position while the drum is held or still and not driven. A driven drum that stands still
stays silent: that is the driver's stale-encoder trip to see.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

REPORT_PERIOD_S = 0.1


@dataclass
class PositionReports:
    period_s: float = REPORT_PERIOD_S

    def __post_init__(self):
        self.last_event_s = -math.inf
        self.last_report_s = -math.inf

    def reset(self) -> None:
        self.__post_init__()

    def events_published(self, now_s: float) -> None:
        self.last_event_s = now_s

    def due(self, now_s: float, held: bool, driven: bool) -> bool:
        """A position report is due now (the caller then publishes it); held: the airborne start's locked winch."""
        still = now_s - self.last_event_s >= self.period_s and not driven
        if (held or still) and now_s - self.last_report_s >= self.period_s:
            self.last_report_s = now_s
            return True
        return False
