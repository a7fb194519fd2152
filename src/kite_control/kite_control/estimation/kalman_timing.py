"""The Kalman filter's two clocks (plain Python): the encoder's device clock against the receive clock, and
the drive torque between current readings, both on the device clock."""
from __future__ import annotations

from typing import Optional, Tuple

from kite_control.estimation.kalman_constants import CLOCK_LEAK_S_PER_S, COUNT_INTERVAL_S, HOLD_S


class DeviceClock:
    """Receive time minus device time: the lower envelope over the events (the least delayed is on time)."""

    def __init__(self):
        self.offset: Optional[float] = None      # receive time - device time of encoder events, s
        self.offset_t: Optional[float] = None    # the receive time it was last updated at, s

    def start(self, t_s: float, event_time_s: float) -> None:
        self.offset, self.offset_t = t_s - event_time_s, t_s

    def note(self, t_s: float, event_time_s: float) -> None:
        """A new encoder event; the offset may creep up slowly in case the two clocks run at different rates."""
        off = t_s - event_time_s
        self.offset += CLOCK_LEAK_S_PER_S * max(0.0, t_s - self.offset_t)
        if off < self.offset:
            self.offset = off
        self.offset_t = t_s

    def device_time(self, t_s: float) -> float:
        """A receive time on the device clock (what the analog readings and the output refer to)."""
        return t_s - self.offset


class DriveTorque:
    """The drive torque interpolated between current readings, so that events received after a reading (in a
    batch) are predicted with the torque of their own time."""

    def __init__(self):
        self.clear()

    def clear(self) -> None:
        self.latest: Optional[Tuple[float, float]] = None     # latest reading (device time, N m)
        self.previous: Optional[Tuple[float, float]] = None   # the one before it

    def note(self, t_dev: float, torque_nm: float) -> None:
        if self.latest is not None and torque_nm == self.latest[1]:
            return
        if self.latest is not None and t_dev - self.latest[0] > 2.0 * HOLD_S:
            self.previous = (t_dev - COUNT_INTERVAL_S, self.latest[1])   # held, then one interval to change
        else:
            self.previous = self.latest
        self.latest = (t_dev, torque_nm)

    def at(self, t: float) -> float:
        t1, u1 = self.latest
        if self.previous is None or t >= t1:
            return u1
        t0, u0 = self.previous
        if t <= t0 or t1 <= t0:
            return u0
        return u0 + (u1 - u0) * (t - t0) / (t1 - t0)

    def mean(self, t_a: float, t_b: float) -> float:
        """Over a step: the mean of its two ends."""
        return 0.5 * (self.at(t_a) + self.at(t_b))
