"""Detections the controller makes itself, from the estimate and the autopilot's telemetry (plain Python).

The reactions are the PhaseMachine's (reactions.py) and are listed in docs/controller.md (safe reactions):
- cable break: the estimated tension (eq 3.26), averaged over reactionr.cable_break_mean_s, stays below
  limits.tension_margin_n for reactionr.cable_break_time_s (not above it for cable_break_reset_s in
  between) while a flying mode pulls on the cable. The mean, because the Kalman estimate scatters a few
  newtons around a low reel-in tension; only the duration tells a break from the slack at a phase turn.
  Reaction: FAULT, drives ramped to zero, retrieve pitch.
- glider stall: airspeed below stall.airspeed_mps (15 m/s: the thesis's aero model ends there) with the nose
  more than stall.pitch_excess_rad above the pitch set-point we send, for stall.debounce_s, glider off the
  ground. Low airspeed alone is normal at the phase turns; an autopilot that no longer holds our pitch is
  not. Reaction: reel in at the retrieve current and pitch (the pull raises the apparent wind, the lower
  pitch the angle of attack); FAULT holding that if it lasts stall.fault_s.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.settings import ControllerSettings
from kite_control.estimation.base import StateEstimate


@dataclass(frozen=True)
class Verdict:
    cable_break: Optional[str] = None    # why a cable break is concluded (None: not detected)
    stall: bool = False                  # the glider is stalled now (debounced)
    stall_fault: Optional[str] = None    # why the stall has lasted too long (None: not yet)


class Supervision:
    def __init__(self, settings: ControllerSettings):
        self.settings = settings
        self.reset()

    def reset(self) -> None:
        self._low_since: Optional[float] = None
        self._tension_times: deque = deque()      # the estimated tensions over the last cable_break_mean_s,
        self._tensions: deque = deque()           # kept apart so that sum() runs in C (the batch's hot path)
        self._high_since: Optional[float] = None
        self._slow_since: Optional[float] = None
        self._stalled = False

    def update(self, t_s: float, state: Optional[StateEstimate], glider: Optional[GliderInfo],
               active: bool, pitch_setpoint_rad: float = 0.0) -> Verdict:
        """state: a fresh, valid estimate or None; glider: fresh telemetry with the link up, or None;
        active: a mode that pulls on a flying glider (DEPLOY, RETRIEVE, AUTO, ADAPTIVE, FAULT holding);
        pitch_setpoint_rad: the pitch set-point being sent to the autopilot."""
        if not active:
            self.reset()
            return Verdict()
        r, margin, st_s = self.settings.reactions, self.settings.limits.tension_margin_n, self.settings.stall
        cable = None
        if state is not None and state.valid:
            # the estimate is noisy (+-10 N on a free drum): the clock stops only when the tension has been
            # back above the margin for cable_break_reset_s
            self._tension_times.append(t_s)
            self._tensions.append(state.tension_n)
            while self._tension_times and t_s - self._tension_times[0] > r.cable_break_mean_s:
                self._tension_times.popleft()
                self._tensions.popleft()
            tension = sum(self._tensions) / len(self._tensions)
            if tension < margin:
                self._high_since = None
            elif self._high_since is None:
                self._high_since = t_s
            if self._high_since is not None and t_s - self._high_since >= r.cable_break_reset_s:
                self._low_since = None
            elif tension < margin or self._low_since is not None:
                self._low_since = t_s if self._low_since is None else self._low_since
                low_s = t_s - self._low_since
                if low_s >= r.cable_break_time_s:
                    cable = (f'cable break: mean estimated tension below limits.tension_margin_n {margin:g} N for '
                             f'{low_s:.1f} s (reactions.cable_break_time_s {r.cable_break_time_s:g} s, longer than any '
                             f'normal slack; now {tension:.1f} N)')
            else:
                self._low_since = None
        stall, stall_fault = False, None
        if glider is not None and not glider.on_ground(r.ground_altitude_m):
            # hysteresis: a stall ends only once the airspeed is back above the threshold by the margin
            limit = st_s.airspeed_mps + (st_s.recover_margin_mps if self._stalled else 0.0)
            nose_up = glider.pitch_rad - pitch_setpoint_rad > st_s.pitch_excess_rad
            if glider.airspeed_mps < limit and (nose_up or self._stalled):
                self._slow_since = t_s if self._slow_since is None else self._slow_since
                slow_s = t_s - self._slow_since
                self._stalled = self._stalled or slow_s >= st_s.debounce_s
                stall = self._stalled
                if stall and slow_s >= st_s.fault_s:
                    excess = glider.pitch_rad - pitch_setpoint_rad
                    stall_fault = (f'glider stall: airspeed {glider.airspeed_mps:.1f} m/s below stall.airspeed_mps '
                                   f'{st_s.airspeed_mps:g} m/s, nose {excess:.2f} rad above the set-point, for '
                                   f'{slow_s:.1f} s (stall.fault_s {st_s.fault_s:g} s): holding the retrieve '
                                   'current')
            else:
                self._slow_since, self._stalled = None, False
        return Verdict(cable, stall, stall_fault)
