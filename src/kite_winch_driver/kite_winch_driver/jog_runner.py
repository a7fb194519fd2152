"""One jog at a time through the safety (plain Python): the core calls it with its lock held.

The jog's command goes through the same gate, pulse frame and trips as the controller's (a trip aborts the
jog); commands from /winch/command are refused meanwhile, and the driver is left not armed afterwards. A
polarity jog's verdict (polarity.py) is kept: a failed one blocks arming by the controller.
"""
from __future__ import annotations

from typing import Callable, Optional, Tuple

from kite_model.contract import FAULT_NAMES
from kite_winch_driver import polarity
from kite_winch_driver.jog import JogRequest, JogResult, JogRun, refusal
from kite_winch_driver.safety import Safety
from kite_winch_driver.safety_state import CONTROLLER_LATCHES

Done = Callable[[JogResult], None]


class JogRunner:
    def __init__(self, safety: Safety):
        self.safety = safety
        self.count: Optional[int] = None       # the reported encoder count, once one has been seen
        self.run: Optional[JogRun] = None
        self.polarity = polarity.PolarityState()
        self._on_done: Optional[Done] = None

    @property
    def busy(self) -> bool:
        return self.run is not None

    def _hardware_faults(self) -> str:
        bits = self.safety.latches.bits & ~CONTROLLER_LATCHES
        return ', '.join(FAULT_NAMES.get(b, str(b)) for b in FAULT_NAMES if bits & b)

    def start(self, t: float, req: JogRequest, configured: bool, on_done: Done) -> Optional[str]:
        s, cmd = self.safety, self.safety.gate.command
        driving = max(abs(cmd.main_v), abs(cmd.storage_v)) if s.armed and cmd is not None else 0.0
        why = refusal(req, s.settings.jog, configured, s.active, driving, self._hardware_faults(),
                      s.readings.motor_speed_at(t), self.busy)
        if why:
            return why
        self.run, self._on_done = JogRun(req, t, self.count), on_done
        s.latches.note(f'jog by {req.origin or "unknown"}: main {req.main_voltage_v:+.2f} V, storage '
                       f'{req.storage_voltage_v:+.2f} V for {req.duration_s:g} s'
                       + (' (polarity check)' if req.check_polarity else ''))
        return None

    def step(self, t: float) -> Optional[Tuple[Done, JogResult]]:
        """Before a frame: feed the jog's command, or finish it (returns what to call outside the lock)."""
        run = self.run
        if run is None:
            return None
        faults = self._hardware_faults()
        if faults and not run.aborted:
            run.aborted = f'jog aborted by a trip: {self.safety.latches.text()}'
        if not self.safety.active and run.req.drives and not run.aborted:
            run.aborted = 'jog aborted: the driver was deactivated'
        if not run.done(t):
            gate = self.safety.gate
            seq = gate.command.sequence + 1 if gate.command is not None else 0
            main_v, storage_v = run.command(t)
            self.safety.on_command(t, main_v, storage_v, True, seq)
            return None
        return self._finish()

    def _finish(self) -> Tuple[Done, JogResult]:
        run, done = self.run, self._on_done
        self.run = self._on_done = None
        self.safety.gate.reset()                    # not armed: the controller arms again
        result = run.result()
        if run.req.check_polarity:
            passed, why = polarity.verdict(run.req, result, self.safety.settings.jog)
            if result.success:
                self.polarity.judged(passed, why, self.safety.settings.polarity)
            result.success, result.message = passed, why
        self.safety.latches.note(f'jog by {run.req.origin or "unknown"} done: {result.message}')
        return done, result

    def abort(self, why: str) -> None:
        if self.run is not None and not self.run.aborted:
            self.run.aborted = why

    def note_analog(self, t: float) -> None:
        if self.run is not None:
            self.run.note_analog(t, self.safety.readings)

    def note_encoder(self, t: float, position: int, change: int) -> None:
        self.count = position
        if self.run is not None:
            self.run.note_encoder(t, position, change)
