"""The ladder of safe reactions (docs/controller.md, safe reactions): what the inputs say each tick, and
which reaction the worst of them calls for, in order of severity."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.requests import DRIVER_SELF_CLEARING, Context, link_ok
from kite_control.control.settings import ControllerSettings
from kite_control.control.supervision import Supervision, Verdict
from kite_control.estimation.base import StateEstimate
from kite_model.contract import (
    LIMIT_CABLE_BREAK,
    LIMIT_DRIVER_FAULT,
    LIMIT_LINK_LOST,
    LIMIT_STALE_ESTIMATE,
    LIMIT_STALL,
)

FAULT, STALL, WORSE = 'fault', 'stall', 'worse'


@dataclass(frozen=True)
class Inputs:
    """The tick's inputs as the reactions read them."""
    stale: bool
    invalid_long: bool           # stale because flagged not valid for too long
    faults: int                  # driver fault bits that are faults for the controller
    link: bool
    seen: Verdict                # the controller's own detections (supervision.py)
    flags: int                   # LIMIT_* bits these give


@dataclass(frozen=True)
class Reaction:
    kind: str                    # FAULT, STALL (reel in), WORSE (a held FAULT ramps down after all)
    reason: str = ''
    hold: bool = False           # FAULT holding the retrieve law instead of ramping to zero
    bits: int = 0                # LIMIT_* bits shown while the FAULT lasts


class Reactions:
    def __init__(self, settings: ControllerSettings):
        self.settings = settings
        self.supervision = Supervision(settings)    # cable break, stall
        self._invalid_since: Optional[float] = None

    def read(self, ctx: Context, active: bool, pitch_setpoint_rad: float) -> Inputs:
        """active: a mode that pulls on a flying glider (the flying modes, or FAULT holding)."""
        r, t, state = self.settings.reactions, ctx.t_s, ctx.state
        # invalid (the estimator's own uncertainty, e.g. near zero speed) is a fault only when it lasts:
        # a reversing drum passes through it every cycle
        if state is not None and not state.valid:
            self._invalid_since = t if self._invalid_since is None else self._invalid_since
        else:
            self._invalid_since = None
        invalid_long = self._invalid_since is not None and t - self._invalid_since > r.invalid_timeout_s
        stale = state is None or t - state.t_s > r.estimate_timeout_s or invalid_long
        faults = ctx.driver_faults & ~DRIVER_SELF_CLEARING
        link = link_ok(ctx, r.glider_timeout_s)
        seen = self.supervision.update(t, None if stale else state, ctx.glider if link else None, active,
                                       pitch_setpoint_rad)
        flags = ((LIMIT_STALE_ESTIMATE if stale else 0) | (LIMIT_DRIVER_FAULT if faults else 0)
                 | (0 if link else LIMIT_LINK_LOST) | (LIMIT_CABLE_BREAK if seen.cable_break else 0)
                 | (LIMIT_STALL if seen.stall else 0))
        return Inputs(stale, invalid_long, faults, link, seen, flags)

    def decide(self, inp: Inputs, ctx: Context, running: bool, flying: bool,
               fault_holding: bool) -> Optional[Reaction]:
        """running: a mode other than STOP and FAULT; flying: one of the flying modes."""
        seen = inp.seen
        if running:
            if inp.stale:
                why = _stale_why(ctx.t_s, ctx.state, inp.invalid_long, self._invalid_since)
                return Reaction(FAULT, f'{why}: drives ramped to zero')
            if inp.faults:
                return Reaction(FAULT, f'driver fault flags 0x{inp.faults:x}: drives ramped to zero')
            if seen.cable_break:
                return Reaction(FAULT, f'{seen.cable_break}: drives ramped to zero', bits=LIMIT_CABLE_BREAK)
            if flying and self.settings.reactions.require_autopilot and not inp.link:
                return Reaction(FAULT, 'autopilot link lost: holding the retrieve current', hold=True)
            if seen.stall_fault:
                return Reaction(FAULT, seen.stall_fault, hold=True, bits=LIMIT_STALL)
            return Reaction(STALL) if seen.stall else None
        if fault_holding and (inp.stale or inp.faults or seen.cable_break):
            worse = 'stale winch state' if inp.stale else ('driver fault' if inp.faults else 'cable break')
            return Reaction(WORSE, f'; then {worse}: ramped to zero', bits=LIMIT_CABLE_BREAK if seen.cable_break else 0)
        return None


def _stale_why(t_s: float, state: Optional[StateEstimate], invalid_long: bool,
               invalid_since: Optional[float]) -> str:
    if state is None:
        return 'no winch state'
    if invalid_long:
        return f'winch state not valid for {t_s - invalid_since:.1f} s'
    return f'winch state {t_s - state.t_s:.2f} s old'


def stall_reason(glider: GliderInfo) -> str:
    return f'glider stall (airspeed {glider.airspeed_mps:.1f} m/s): reel-in at the retrieve current'
