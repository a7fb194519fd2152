"""The servo board's own dead-man: RCServo.enableFailsafe on both servo channels (phidget backend).

The library's contract (Phidget22/Devices/RCServo.py, the Phidgets Failsafe Guide): enableFailsafe(ms) starts
a recurring timer on the board; resetFailsafe() reloads it (setTargetPosition does not); when it runs out the
channel disengages -- it stops sending pulses -- fires the error event EEPHIDGET_FAILSAFE (4108) and refuses
every command with EPHIDGET_FAILSAFE (59) until it is closed and reopened. A board or firmware without the
feature refuses enableFailsafe with EPHIDGET_UNSUPPORTED (20). With no pulses the Sabertooth in R/C mode, its
timeout failsafe on, stops both motors: a driver that is killed or hangs cannot leave a pulse running.
"""
from __future__ import annotations

from typing import Any, Callable, Dict, Optional

EPHIDGET_UNSUPPORTED = 20
EPHIDGET_FAILSAFE = 59
EEPHIDGET_FAILSAFE = 4108


class ServoFailsafe:
    def __init__(self, exception_type: type, describe: Callable[[Exception], str]):
        self.exc, self.describe = exception_type, describe
        self.on: Dict[str, int] = {}          # servo key -> failsafe time in force, ms
        self.problems: Dict[str, str] = {}    # servo key -> why that channel has none
        self.notes: Dict[str, str] = {}

    def enable(self, key: str, label: str, ch: Any, want_s: float) -> None:
        """enableFailsafe(want_s, within the board's range) on one channel; a refusal is kept in `problems`."""
        try:
            lo, hi = int(ch.getMinFailsafeTime()), int(ch.getMaxFailsafeTime())
            ms = min(max(int(round(want_s * 1000.0)), lo), hi)
            ch.enableFailsafe(ms)
        except self.exc as exc:
            self.on.pop(key, None)
            if getattr(exc, 'code', None) == EPHIDGET_UNSUPPORTED:
                self.problems[key] = (f'{label} refuses RCServo.enableFailsafe ({self.describe(exc)}): the board or '
                                      'its firmware has no hardware failsafe')
            else:
                self.problems[key] = f'{label}: enableFailsafe failed: {self.describe(exc)}'
            return
        self.on[key] = ms
        self.problems.pop(key, None)
        if ms != int(round(want_s * 1000.0)):
            self.notes[key] = f'{label}: failsafe time {ms} ms (hardware_failsafe_s {want_s:g} s is outside the ' \
                              f'board\'s {lo}-{hi} ms)'

    def reset(self, key: str, ch: Any) -> None:
        """Reload the timer (every frame); raises the library's exception (59 once it has fired)."""
        if key in self.on:
            ch.resetFailsafe()

    def fired(self, key: str) -> None:
        self.on.pop(key, None)
        self.problems[key] = f'the failsafe of {key} fired: the channel is being reopened'

    def missing(self) -> Optional[str]:
        """Why the outputs are not covered by the hardware failsafe (None when both channels are)."""
        if all(k in self.on for k in ('servo_main', 'servo_storage')):
            return None
        missing = [self.problems[k] for k in ('servo_main', 'servo_storage') if k not in self.on and k in self.problems]
        return '; '.join(missing) or 'RCServo failsafe not enabled on both servo channels'

    def status(self) -> str:
        if self.missing() is None:
            times = sorted(set(self.on.values()))
            return f"on: {'/'.join(str(t) for t in times)} ms on the main and storage servo channels"
        return f'OFF: {self.missing()}'
