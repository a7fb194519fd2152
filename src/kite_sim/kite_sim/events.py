"""Discrete events of the plant, flagged (SimTruth EVENT_* bits), never silently integrated through.

- on ground: before launch the glider rests on the ground at the end of the laid-out tether; it lifts
  off when its lift exceeds its weight (then `launched` is set).
- slack: the coupled winch/tether solution would need a negative tension; the tether model is invalid
  there, so the tension is clamped at 0, the two bodies move apart, and the flag stays set until the
  tether is taut again.
- stall: apparent wind below 15 m/s, where the thesis's aero model (clamped to 15-50 m/s) stops being valid.
- crash: altitude <= 0 after launch; the glider is frozen where it hit.
- released: the cable was released from the glider (or broke); the tether is detached for good.

update() checks and applies the transitions at each RK4 sub-step's start, on the exact state.
"""
from __future__ import annotations

import math

from kite_model.contract import EVENT_CRASH, EVENT_ON_GROUND, EVENT_RELEASED, EVENT_SLACK, EVENT_STALL
from kite_sim.state import EMECH, LD, PHI, PHID, SD, TH, THD, L, P, Q, R, S
from kite_sim.tether import SLACK, TAUT, jerk_speed, system_mass

NAMES = {EVENT_SLACK: 'slack', EVENT_STALL: 'stall', EVENT_CRASH: 'crash', EVENT_RELEASED: 'released',
         EVENT_ON_GROUND: 'on_ground'}

STALL_AIRSPEED_MPS = 15.0
MIN_DISTANCE_M = 1.0                # glider closer than this to the winch: it hit the winch (crash)


def describe(bits: int) -> str:
    names = [n for b, n in NAMES.items() if bits & b]
    return ','.join(names) if names else 'none'


class EventLog:
    """Active bits now, plus a history of (t, bit, on) transitions for tests and reports."""

    def __init__(self):
        self.bits = 0
        self.history = []

    def set(self, t_s: float, bit: int, on: bool) -> None:
        if on and not self.bits & bit:
            self.bits |= bit
            self.history.append((t_s, bit, True))
        elif not on and self.bits & bit:
            self.bits &= ~bit
            self.history.append((t_s, bit, False))

    def ever(self, bit: int) -> bool:
        return any(b == bit and on for _, b, on in self.history)


def update(plant, aux) -> bool:
    """Check and apply the transitions at the plant's present state (aux: its outputs there, from
    dynamics.derivative); True if a mode changed, so the stage must be evaluated again."""
    changed = _ground_and_crash(plant, aux)
    changed = _tether(plant, aux) or changed
    stall = (not plant.on_ground and not plant.crashed and plant.aero_on and aux['va'] < STALL_AIRSPEED_MPS)
    plant.log.set(plant.t, EVENT_STALL, stall)
    return changed


def _ground_and_crash(plant, aux) -> bool:
    x, t, changed = plant.x, plant.t, False
    if plant.on_ground and aux['thdd_free'] < 0.0:
        plant.on_ground, plant.launched, changed = False, True, True   # lift exceeds weight: lift-off
        plant.log.set(t, EVENT_ON_GROUND, False)
    if not plant.crashed and x[L] < MIN_DISTANCE_M:
        plant.on_ground, plant.launched = False, True   # pulled into the winch: treated as a crash
    if plant.launched and not plant.on_ground and not plant.crashed:
        height = x[L] * math.cos(x[PHI]) * math.cos(x[TH])
        if height <= 0.0 or x[L] < MIN_DISTANCE_M:
            plant.crashed, changed = True, True
            for i in (LD, PHID, THD, P, Q, R):
                x[i] = 0.0
            if plant.tether == TAUT:
                plant.tether = SLACK
            plant.log.set(t, EVENT_CRASH, True)
    return changed


def _tether(plant, aux) -> bool:
    x = plant.x
    if plant.tether == TAUT and aux['tension'] < 0.0 and not plant.crashed:
        plant.tether = SLACK
        plant.log.set(plant.t, EVENT_SLACK, True)
        return True
    if plant.tether == SLACK and not plant.crashed and x[L] >= x[S] and x[LD] >= x[SD]:
        _take_up_slack(plant)
        return True
    return False


def _take_up_slack(plant) -> None:
    """The glider takes up the slack: an inelastic jerk gives glider and winch their common speed."""
    x, jammed = plant.x, plant.injected.drum_jammed
    m = system_mass(plant.glider.mass_kg, plant.cable_kpm, x[L])       # eq 3.29
    mw = plant.winch.mass_kg
    # a jammed drum does not give: the glider stops dead at the taut tether
    v = 0.0 if jammed else jerk_speed(m, x[LD], mw, x[SD])
    x[EMECH] += 0.5 * mw * (v * v - x[SD] * x[SD])   # work of the impulsive tension on the winch
    x[LD] = x[SD] = v
    if jammed:
        x[L] = x[S]      # the glider, not the seized drum, gives: no cable paid out by the catch
    else:
        x[S] = x[L]
    plant.tether = TAUT
    plant.log.set(plant.t, EVENT_SLACK, False)
