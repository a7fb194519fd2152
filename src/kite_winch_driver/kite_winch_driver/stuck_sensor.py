"""A current sensor whose reading does not move while what drives the current does (plain Python).

A working 1122 on the InterfaceKit's 10-bit input is never bit-identical for long while the motor is
driven: its noise alone (0.25 A rms in the sim, about 3 ADC steps of 0.076 A) changes the ratio
from one 8 ms reading to the next. A frozen ratio while the applied voltage or the motor speed
changes markedly -- each of which moves the true current by amps (main: 1 V = 5.6 A at R = 0.177 ohm,
20 rad/s = 5.5 A through K_e = 0.0491) -- means a dead sensor, amplifier or cable (the simulator's
`stuck_main_current` fault). A reading at the sensor's rail is excluded: a saturated 1122 is frozen by
nature and is the over-current trip's business.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, Optional


@dataclass
class StuckVerdict:
    duration_s: float
    readings: int
    changes: Dict[str, float]    # marker -> how far it moved (max - min) while the reading stood still


@dataclass
class StuckSensor:
    """Watches one sensor's raw value against markers (applied voltage, motor speed) that must move it."""
    hold_s: float = 0.5
    thresholds: Dict[str, float] = field(default_factory=dict)   # marker -> change that must move the reading
    rails: tuple = (0.0, 1.0)                                    # raw values a saturated sensor sits at

    def __post_init__(self):
        self._value: Optional[float] = None
        self._since = 0.0
        self._n = 0
        self._lo: Dict[str, float] = {}
        self._hi: Dict[str, float] = {}
        self.stuck_value: Optional[float] = None   # set by a verdict; cleared once the reading moves

    def update(self, t: float, value: float, markers: Dict[str, float]) -> Optional[StuckVerdict]:
        """One reading at time t; a verdict when it has stood still too long while a marker moved."""
        if value != self._value or value in self.rails:
            self._value, self._since, self._n = value, t, 1
            self._lo, self._hi = dict(markers), dict(markers)
            if value != self.stuck_value:
                self.stuck_value = None
            return None
        self._n += 1
        for k, x in markers.items():
            self._lo[k] = min(self._lo.get(k, x), x)
            self._hi[k] = max(self._hi.get(k, x), x)
        if t - self._since < self.hold_s:
            return None
        changes = {k: self._hi[k] - self._lo[k] for k in markers}
        if any(changes[k] >= limit for k, limit in self.thresholds.items() if k in changes):
            self.stuck_value = value
            return StuckVerdict(t - self._since, self._n, changes)
        return None
