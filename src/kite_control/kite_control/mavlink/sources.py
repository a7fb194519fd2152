"""Only the configured autopilot is believed (plain Python).

Every decoded message passes SourceFilter.accept before any handler sees it: telemetry, acks and
heartbeats from any other system or component (another ground station, a laptop on the airfield
Wi-Fi pretending to be a glider, a second vehicle on the same radio channel) are dropped and
counted, by source and type, for /diagnostics. The system id is not a secret: anyone can send
frames as system 1, so against a deliberate spoofer only signing helps (signing.py).
"""
from __future__ import annotations

from collections import Counter
from typing import Dict, Tuple

from kite_control.mavlink.counters import Counters


class SourceFilter:
    def __init__(self, counters: Counters, target_system: int, target_component: int):
        self.counters = counters
        self.target = (target_system, target_component)   # component 0: any component of the system
        self.by_source: Counter = Counter()               # (system, component) -> messages dropped
        self._types: Dict[Tuple[int, int], Counter] = {}
        self.last_foreign = ''

    def accept(self, msg) -> bool:
        source = (msg.get_srcSystem(), msg.get_srcComponent())
        system, component = self.target
        if source[0] == system and (component == 0 or source[1] == component):
            return True
        self.counters.foreign_messages += 1
        if source not in self.by_source and len(self.by_source) >= 64:  # bounded: a scan over all ids
            source = (-1, -1)
        self.by_source[source] += 1
        self._types.setdefault(source, Counter())[msg.get_type()] += 1
        self.last_foreign = f'{msg.get_type()} from {self._name(source)}'
        return False

    @staticmethod
    def _name(source: Tuple[int, int]) -> str:
        return 'other sources' if source == (-1, -1) else f'{source[0]}/{source[1]}'

    def summary(self, limit: int = 4) -> str:
        """e.g. '42/1: 120 (ATTITUDE 100, COMMAND_ACK 20); 255/190: 3 (HEARTBEAT 3)' (busiest first)."""
        parts = []
        for source, n in self.by_source.most_common(limit):
            types = ', '.join(f'{t} {k}' for t, k in self._types[source].most_common(3))
            parts.append(f'{self._name(source)}: {n} ({types})')
        more = len(self.by_source) - limit
        return '; '.join(parts) + (f'; {more} more sources' if more > 0 else '')
