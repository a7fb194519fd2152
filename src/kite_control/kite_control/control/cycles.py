"""Per-cycle energy accounting: a cycle is one reel-out followed by one reel-in."""
from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass
from typing import Deque, List, Optional

from kite_control.control.relay import PHASE_REEL_IN, PHASE_REEL_OUT


@dataclass
class CycleStats:
    """Field names as kite_interfaces/CycleStats."""
    index: int = 0
    start_time_s: float = 0.0
    duration_s: float = 0.0
    mech_energy_j: float = 0.0
    elec_energy_generated_j: float = 0.0
    mean_mech_power_w: float = 0.0
    mean_elec_power_w: float = 0.0
    efficiency: float = 0.0
    cable_min_m: float = float('inf')
    cable_max_m: float = float('-inf')

    def as_dict(self) -> dict:
        return asdict(self)


class CycleAccounting:
    """Integrates mechanical (T*v) and generated electrical (-V*i) power over whole cycles."""

    def __init__(self, keep: int = 20):
        self.cycles: Deque[CycleStats] = deque(maxlen=keep)
        self.count = 0
        self._open: Optional[CycleStats] = None
        self._seen_reel_in = False
        self._last_phase = 0

    def abandon(self) -> None:
        """Leaving the cycling modes: a partial cycle is not a cycle."""
        self._open = None
        self._seen_reel_in = False
        self._last_phase = 0

    def update(self, t_s: float, dt_s: float, phase: int, mech_power_w: float, elec_power_w: float,
               cable_length_m: float) -> Optional[CycleStats]:
        closed = None
        if phase == PHASE_REEL_OUT and self._last_phase != PHASE_REEL_OUT:
            if self._open is not None and self._seen_reel_in:
                closed = self._close(t_s)
            self._open = CycleStats(index=self.count + 1, start_time_s=t_s)
            self._seen_reel_in = False
        if phase == PHASE_REEL_IN:
            self._seen_reel_in = True
        self._last_phase = phase
        c = self._open
        if c is not None and phase in (PHASE_REEL_OUT, PHASE_REEL_IN):
            c.mech_energy_j += mech_power_w * dt_s
            c.elec_energy_generated_j += elec_power_w * dt_s
            c.cable_min_m = min(c.cable_min_m, cable_length_m)
            c.cable_max_m = max(c.cable_max_m, cable_length_m)
        return closed

    def _close(self, t_s: float) -> CycleStats:
        c = self._open
        c.duration_s = t_s - c.start_time_s
        if c.duration_s > 0:
            c.mean_mech_power_w = c.mech_energy_j / c.duration_s
            c.mean_elec_power_w = c.elec_energy_generated_j / c.duration_s
        c.efficiency = c.elec_energy_generated_j / c.mech_energy_j if c.mech_energy_j > 0 else 0.0
        self.count += 1
        self.cycles.append(c)
        return c

    @property
    def last(self) -> Optional[CycleStats]:
        return self.cycles[-1] if self.cycles else None

    def as_list(self) -> List[dict]:
        return [c.as_dict() for c in self.cycles]


def summarise(cycles: List[CycleStats], skip: int = 0) -> dict:
    """Mean powers over whole cycles (energy sum / duration sum), after `skip` warm-up cycles."""
    use = cycles[skip:]
    dur = sum(c.duration_s for c in use)
    mech = sum(c.mech_energy_j for c in use)
    elec = sum(c.elec_energy_generated_j for c in use)
    return {
        'cycles': len(use),
        'mean_mech_power_w': mech / dur if dur > 0 else 0.0,
        'mean_elec_power_w': elec / dur if dur > 0 else 0.0,
        'efficiency': elec / mech if mech > 0 else 0.0,
        'cycle_duration_s': dur / len(use) if use else 0.0,
    }
