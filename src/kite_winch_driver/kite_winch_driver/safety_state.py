"""What the safety's parts share: the latest readings, the outputs of the last frame and the fault latches.

Plain Python. A trip latches its bit with the first cause; the latches say which are new (to publish at
once) and keep the log lines (arming, e-stop, the overdrive window) for the driver to write.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Tuple

from kite_model.contract import FAULT_COMMAND_STALE as COMMAND_STALE
from kite_model.contract import FAULT_NAMES, flag_names
from kite_model.contract import FAULT_NOT_ARMED as NOT_ARMED
from kite_model.rc_pulse import NEUTRAL_US

# cleared by the controller (a command with arm=true), not by rearm()
CONTROLLER_LATCHES = COMMAND_STALE | NOT_ARMED


def fault_names(bits: int) -> List[str]:
    return flag_names(bits, FAULT_NAMES)


@dataclass
class Readings:
    """Latest sensor values in SI (and raw), as the driver publishes them."""
    main_ratio: float = float('nan')
    storage_ratio: float = float('nan')
    battery_sensor_v: float = float('nan')
    main_current_a: float = 0.0
    storage_current_a: float = 0.0
    battery_v: float = float('nan')
    analog_time: Optional[float] = None
    encoder_position: int = 0
    encoder_event_time_s: float = 0.0
    encoder_events: int = 0
    encoder_time: Optional[float] = None
    motor_speed_radps: float = 0.0          # main motor, from successive encoder events (device time)
    storage_speed_radps: float = 0.0
    storage_current_filtered_a: float = 0.0
    heat_a2: float = 0.0                    # I^2t state: low-passed i^2, A^2 (steady state: the RMS current^2)

    def motor_speed_at(self, t: float) -> float:
        """Main motor speed from the encoder; a silent encoder (no event for 0.1 s) means standing still."""
        return self.motor_speed_radps if self.encoder_time is not None and t - self.encoder_time <= 0.1 else 0.0


@dataclass
class Outputs:
    main_pulse_us: float = NEUTRAL_US
    storage_pulse_us: float = NEUTRAL_US
    main_applied_v: float = 0.0
    storage_applied_v: float = 0.0
    main_saturated: bool = False
    storage_saturated: bool = False
    engaged: bool = False
    faults: int = 0
    cause: str = ''


class Latches:
    """The latched fault bits with the cause of each, the faults not yet reported and the log lines."""

    def __init__(self):
        self.bits = 0
        self.causes: Dict[int, str] = {}
        self._new: List[Tuple[int, str]] = []
        self._log: List[str] = []

    def trip(self, bit: int, cause: str) -> None:
        if not self.bits & bit:
            self.bits |= bit
            self.causes[bit] = cause
            self._new.append((bit, cause))

    def note(self, line: str) -> None:
        self._log.append(line)

    def take_new(self) -> List[Tuple[int, str]]:
        new, self._new = self._new, []
        return new

    def take_log(self) -> List[str]:
        log, self._log = self._log, []
        return log

    def text(self) -> str:
        """The causes of the latched faults, oldest first."""
        return '; '.join(c for b, c in self.causes.items() if self.bits & b)

    def clear_stale(self) -> None:
        """Armed by the controller: the watchdog latch and the not-armed cause go."""
        self.bits &= ~COMMAND_STALE
        self.causes.pop(COMMAND_STALE, None)
        self.causes.pop(NOT_ARMED, None)

    def clear_hardware(self) -> List[str]:
        """Rearmed: every latch but the controller's goes; returns the names cleared."""
        cleared = fault_names(self.bits & ~CONTROLLER_LATCHES)
        self.bits &= CONTROLLER_LATCHES
        for bit in list(self.causes):
            if not bit & CONTROLLER_LATCHES:
                del self.causes[bit]
        return cleared
