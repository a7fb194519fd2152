"""The controller's side of the safety: the latest WinchCommand, arming by arm=true and the command watchdog
(plain Python). COMMAND_STALE and NOT_ARMED clear here, by a fresh command with arm=true, not by rearm().
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from kite_model.contract import FAULT_COMMAND_STALE as COMMAND_STALE
from kite_winch_driver.safety_state import Latches


@dataclass
class Command:
    t: float
    main_v: float
    storage_v: float
    sequence: int


class CommandGate:
    def __init__(self, latches: Latches):
        self.latches = latches
        self.armed = False
        self.command: Optional[Command] = None
        self.sequence_gaps = 0

    def reset(self) -> None:
        """Activated or deactivated: no command, not armed."""
        self.armed = False
        self.command = None

    def on_command(self, t: float, main_v: float, storage_v: float, arm: bool, sequence: int) -> Optional[str]:
        """A WinchCommand (arm: arm=true and the driver active); returns why it was refused, or None."""
        if not (math.isfinite(main_v) and math.isfinite(storage_v)):
            return f'refused command {sequence}: voltages must be numbers (main {main_v!r}, storage {storage_v!r})'
        if self.command is not None and sequence != self.command.sequence + 1:
            self.sequence_gaps += 1
        self.command = Command(t, main_v, storage_v, sequence)
        if arm and not self.armed:
            self.armed = True
            self.latches.clear_stale()
            self.latches.note(f'armed by command {sequence}')
        return None

    def check_watchdog(self, t: float, watchdog_s: float) -> None:
        """Armed and no command for watchdog_s: COMMAND_STALE, not armed until the controller re-arms."""
        cmd = self.command
        if self.armed and cmd is not None and t - cmd.t > watchdog_s:
            self.armed = False
            self.latches.trip(COMMAND_STALE, f'command stale: last WinchCommand {t - cmd.t:.3f} s ago (watchdog '
                                             f'{watchdog_s:g} s); waiting for arm=true')
