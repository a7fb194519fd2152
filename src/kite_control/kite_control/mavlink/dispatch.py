"""One reader loop hands each decoded message to the one handler registered for its type (plain Python).

Handlers update the shared BridgeContext and name the ROS outputs that changed. Under a flood a type's
outputs are capped at max_rate_hz on average, with bursts of max_rate_hz * burst_s allowed (its state is
still updated), so a chattering autopilot cannot swamp the ROS graph.
"""
from __future__ import annotations

import threading
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Tuple

from kite_control.mavlink.counters import Counters
from kite_control.mavlink.handlers import HANDLERS
from kite_control.mavlink.link import LinkMonitor
from kite_control.mavlink.release import AckBoard
from kite_control.mavlink.telemetry import GliderTelemetry

Handler = Callable[[object, 'BridgeContext', float], set]
UNCAPPED = frozenset({'link'})  # link state changes always go out


@dataclass
class BridgeContext:
    target_system: int = 1
    target_component: int = 1
    own_system: int = 255           # this ground station: acks addressed elsewhere are not ours
    own_component: int = 190
    glider: GliderTelemetry = field(default_factory=GliderTelemetry)
    link: LinkMonitor = field(default_factory=LinkMonitor)
    acks: AckBoard = field(default_factory=AckBoard)
    counters: Counters = field(default_factory=Counters)
    rejections: int = 0
    last_rejection: str = ''
    acks_for_others: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock)  # guards glider against the ROS threads

    def rejected(self, msg_type: str, why: str) -> None:
        self.rejections += 1
        self.last_rejection = f'{msg_type}: {why}'


class Dispatcher:
    def __init__(self, handlers: Optional[Dict[str, Handler]] = None, max_rate_hz: float = 100.0,
                 burst_s: float = 0.2):
        self._handlers: Dict[str, Handler] = dict(HANDLERS if handlers is None else handlers)
        # a token bucket per type: bursts from a jittery radio pass, a sustained flood is held to the rate
        self.max_rate_hz = max_rate_hz
        self.burst = max(1.0, max_rate_hz * burst_s)
        self._bucket: Dict[str, Tuple[float, float]] = {}  # type -> (tokens, time)
        self.by_type: Counter = Counter()
        self.unhandled = 0
        self.handler_errors = 0
        self.last_error = ''

    def register(self, msg_type: str, handler: Handler) -> None:
        self._handlers[msg_type] = handler

    def dispatch(self, msg, ctx: BridgeContext, now_s: float) -> set:
        mtype = msg.get_type()
        self.by_type[mtype] += 1
        handler = self._handlers.get(mtype)
        if handler is None:
            self.unhandled += 1
            return set()
        try:
            with ctx.lock:
                outputs = handler(msg, ctx, now_s)
                if outputs:
                    ctx.glider.last_update_s = now_s
        except Exception as exc:  # noqa: BLE001 - one bad handler must not stop the reader loop
            self.handler_errors += 1
            self.last_error = f'{mtype} handler: {type(exc).__name__}: {exc}'
            return set()
        if not outputs or outputs <= UNCAPPED:
            return outputs or set()
        tokens, last = self._bucket.get(mtype, (self.burst, now_s))
        tokens = min(self.burst, tokens + (now_s - last) * self.max_rate_hz)
        if tokens < 1.0:
            self._bucket[mtype] = (tokens, now_s)
            ctx.counters.rate_limited += 1
            return outputs & UNCAPPED
        self._bucket[mtype] = (tokens - 1.0, now_s)
        return outputs
