"""Take what is already queued on a subscription, so a burst is handled in one executor wake-up.

The executor calls a subscription's callback once per wake-up; under load the queue behind it then
overflows and messages are lost (docs/perf/bag.md).
"""
from __future__ import annotations

from typing import Iterator


def drain(sub, raw: bool, limit: int) -> Iterator[tuple]:
    """Up to limit (message, info) pairs already waiting on sub; limit keeps timers getting their turn."""
    for _ in range(limit):
        with sub.handle:
            taken = sub.handle.take_message(sub.msg_type, raw)
        if taken is None:
            return
        yield taken
