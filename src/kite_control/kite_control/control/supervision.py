"""Detections the controller makes itself, from the estimate and the autopilot's telemetry (plain Python).

The reactions are the PhaseMachine's (phases.py) and are listed in docs/controller.md (safe reactions):
- cable break: the estimated tension (eq 3.26, from current and acceleration), averaged over
  cable_break_mean_s, stays below tension_margin_n for cable_break_time_s (not above it for
  cable_break_reset_s in between) while a flying mode pulls on the cable. The mean, not each estimate:
  in AUTO's 3 A reel-ins the true tension is 7-10 N and the Kalman estimate scatters 2-11 N around it, so
  an instantaneous test never saw 0.5 s above 5 N and called a break after 15 s (measured, 20 m/s). A slack tether at a
  phase turn looks the same to the winch, so only the duration tells them apart: the default waits
  longer than the longest normal low-tension episode measured in AUTO and ADAPTIVE batch runs
  (docs/perf/controller_graph.md). Reaction: FAULT, drives ramped to zero, retrieve pitch.
- glider stall: /glider/state airspeed below stall_airspeed_mps (15 m/s: the thesis's aero model ends
  there) with the nose more than stall_pitch_excess_rad above the pitch set-point we send, for
  stall_debounce_s, glider off the ground. Low airspeed alone is normal at the phase turns (AUTO and
  ADAPTIVE dip to 12-13 m/s for seconds, measured); an autopilot that no longer holds our pitch is not.
  Reaction: reel in at the retrieve current and pitch (the pull raises the apparent
  wind, the lower pitch the angle of attack); FAULT holding that if it lasts stall_fault_s.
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
        self._tensions: deque = deque()           # (t, estimated tension) over the last cable_break_mean_s
        self._high_since: Optional[float] = None
        self._slow_since: Optional[float] = None
        self._stalled = False

    def update(self, t_s: float, state: Optional[StateEstimate], glider: Optional[GliderInfo],
               active: bool, pitch_setpoint_rad: float = 0.0) -> Verdict:
        """state: a fresh, valid estimate or None; glider: fresh telemetry with the link up, or None;
        active: a mode that pulls on a flying glider (DEPLOY, RETRIEVE, AUTO, ADAPTIVE, FAULT holding);
        pitch_setpoint_rad: the pitch set-point being sent to the autopilot."""
        s = self.settings
        if not active:
            self.reset()
            return Verdict()
        cable = None
        if state is not None and state.valid:
            # the estimate is noisy (+-10 N on a free drum): the clock stops only when the tension has been
            # back above the margin for cable_break_reset_s
            self._tensions.append((t_s, state.tension_n))
            while self._tensions and t_s - self._tensions[0][0] > s.cable_break_mean_s:
                self._tensions.popleft()
            tension = sum(x for _, x in self._tensions) / len(self._tensions)
            if tension < s.tension_margin_n:
                self._high_since = None
            elif self._high_since is None:
                self._high_since = t_s
            if self._high_since is not None and t_s - self._high_since >= s.cable_break_reset_s:
                self._low_since = None
            elif tension < s.tension_margin_n or self._low_since is not None:
                self._low_since = t_s if self._low_since is None else self._low_since
                low_s = t_s - self._low_since
                if low_s >= s.cable_break_time_s:
                    cable = (f'cable break: mean estimated tension below tension_margin_n {s.tension_margin_n:g} N for '
                             f'{low_s:.1f} s (cable_break_time_s {s.cable_break_time_s:g} s, longer than any normal '
                             f'slack; now {tension:.1f} N)')
            else:
                self._low_since = None
        stall, stall_fault = False, None
        if glider is not None and not glider.on_ground(s.ground_altitude_m):
            # hysteresis: a stall ends only once the airspeed is back above the threshold by the margin
            limit = s.stall_airspeed_mps + (s.stall_recover_margin_mps if self._stalled else 0.0)
            nose_up = glider.pitch_rad - pitch_setpoint_rad > s.stall_pitch_excess_rad
            if glider.airspeed_mps < limit and (nose_up or self._stalled):
                self._slow_since = t_s if self._slow_since is None else self._slow_since
                slow_s = t_s - self._slow_since
                self._stalled = self._stalled or slow_s >= s.stall_debounce_s
                stall = self._stalled
                if stall and slow_s >= s.stall_fault_s:
                    excess = glider.pitch_rad - pitch_setpoint_rad
                    stall_fault = (f'glider stall: airspeed {glider.airspeed_mps:.1f} m/s below stall_airspeed_mps '
                                   f'{s.stall_airspeed_mps:g} m/s, nose {excess:.2f} rad above the set-point, for '
                                   f'{slow_s:.1f} s (stall_fault_s {s.stall_fault_s:g} s): holding the retrieve '
                                   'current')
            else:
                self._slow_since, self._stalled = None, False
        return Verdict(cable, stall, stall_fault)
