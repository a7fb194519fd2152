"""When the recorder fsyncs at once instead of waiting for its period (plain Python).

The moments a field day's bag is read for afterwards are the ones to keep through a power cut:
a change of the controller's mode or AUTO phase (a stop, a fault, a reel-out turning into a
reel-in), a safety flag of the controller coming up (lost link, stale estimate, driver fault,
cable break, stall), and any node's /diagnostics entry turning ERROR (the driver's faults and
e-stop among them). Each method returns the reason to sync now, or None.
"""
from __future__ import annotations

from typing import Dict, Iterable, Optional, Tuple

from kite_model.contract import (
    LIMIT_CABLE_BREAK,
    LIMIT_DRIVER_FAULT,
    LIMIT_LINK_LOST,
    LIMIT_NAMES,
    LIMIT_STALE_ESTIMATE,
    LIMIT_STALL,
    MODE_NAMES,
    flag_names,
)

FAULT_LIMITS = LIMIT_STALE_ESTIMATE | LIMIT_LINK_LOST | LIMIT_DRIVER_FAULT | LIMIT_CABLE_BREAK | LIMIT_STALL
ERROR = 2  # diagnostic_msgs/DiagnosticStatus.ERROR


class SyncTriggers:
    def __init__(self):
        self._controller: Optional[Tuple[int, int, int]] = None
        self._levels: Dict[str, int] = {}

    def controller(self, mode: int, phase: int, limit_flags: int) -> Optional[str]:
        """From /controller/status: a mode or phase change, or a new safety flag."""
        faults = limit_flags & FAULT_LIMITS
        before, self._controller = self._controller, (mode, phase, faults)
        if before is None:
            return None  # the first status seen: nothing changed yet
        if mode != before[0]:
            return f'controller mode {MODE_NAMES.get(before[0], before[0])} -> {MODE_NAMES.get(mode, mode)}'
        if phase != before[1]:
            return f'controller phase {before[1]} -> {phase}'
        new = faults & ~before[2]
        if new:
            return f"controller flag {', '.join(flag_names(new, LIMIT_NAMES))}"
        return None

    def diagnostics(self, entries: Iterable[Tuple[str, int]]) -> Optional[str]:
        """From /diagnostics (name, level) pairs: an entry that turns ERROR."""
        turned = []
        for name, level in entries:
            was = self._levels.get(name)
            self._levels[name] = level
            if level == ERROR and was != ERROR:
                turned.append(name)
        return f"ERROR on /diagnostics: {', '.join(turned)}" if turned else None
