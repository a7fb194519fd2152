"""What the bridge has seen on the wire: good messages, damage of each kind, and floods (plain Python)."""
from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass
class Counters:
    messages_received: int = 0   # valid frames decoded (known and unknown ids)
    bytes_received: int = 0
    bad_crc: int = 0             # known id, checksum wrong (also how a frame cut short mid-stream shows up)
    bad_frames: int = 0          # malformed headers, truncated frames and runs of stray bytes
    truncated: int = 0           # of bad_frames: a frame cut off at the end of a datagram
    stray_bytes: int = 0         # bytes skipped outside any frame
    unknown_ids: int = 0         # well-framed messages with an id the dialect does not know
    flood_windows: int = 0       # 1 s windows in which more than the flood threshold arrived
    rate_limited: int = 0        # messages not published because their type exceeded its rate cap
    reconnects: int = 0          # connection re-opened after a serial or socket loss
    foreign_messages: int = 0    # valid frames from a system/component other than the autopilot: dropped
    unsigned_refused: int = 0    # signing on: frames without a signature (or MAVLink 1) dropped
    bad_signature: int = 0       # signing on: signature does not match the key
    replayed: int = 0            # signing on: timestamp not newer than the stream's last one

    def as_dict(self) -> dict:
        return asdict(self)


class FloodMeter:
    """Counts messages per 1 s window and flags windows above the threshold (a flood)."""

    def __init__(self, counters: Counters, threshold_per_s: float = 2000.0):
        self._c = counters
        self.threshold_per_s = threshold_per_s
        self._window_start = None
        self._in_window = 0
        self.flooding = False
        self.last_rate_per_s = 0.0

    def tick(self, now_s: float, n: int = 1) -> None:
        if self._window_start is None:
            self._window_start = now_s
        if now_s - self._window_start >= 1.0:
            self._close_window(now_s)
        self._in_window += n
        if not self.flooding and self._in_window > self.threshold_per_s:
            self.flooding = True  # counted once per window, as soon as it crosses
            self._c.flood_windows += 1

    def _close_window(self, now_s: float) -> None:
        self.last_rate_per_s = self._in_window / max(now_s - self._window_start, 1e-9)
        self._window_start = now_s
        self._in_window = 0
        self.flooding = False
