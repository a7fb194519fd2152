"""The autopilot's pitch step response on a fixed tether: how its gains were chosen (docs/sim.md, Autopilot).

The glider flies on a locked winch (Plant.lock_winch) at a steady wind, settles at the first pitch, then
the set-point steps; rise time (10-90 %), overshoot and the error 5 s after the step are measured on the
plant's true pitch. Plain Python: the benchmark and the tests call it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario

SETTLE_S = 30.0      # the airborne start's swing dies out on the cable's drag before the step
AFTER_S = 10.0
TICK_S = 0.01


@dataclass(frozen=True)
class StepResponse:
    wind_mps: float
    airspeed_mps: float
    from_deg: float
    to_deg: float
    rise_time_s: float         # 10 % -> 90 % of the step (nan: never reached)
    overshoot_pct: float       # past the new set-point, % of the step
    error_at_5s_deg: float     # set-point minus pitch, 5 s after the step
    max_elevator_rad: float    # largest |elevator| after the step (the surface limit shows saturation)


def pitch_step(wind_mps: float, from_deg: float = 5.0, to_deg: float = 10.0,
               overrides: Sequence[str] = (), scenario: str = 'baseline') -> StepResponse:
    sc = load_scenario(scenario, [f'wind.speed_mps={wind_mps}', 'sim.start=airborne',
                                  f'glider.pitch_setpoint_deg={from_deg}', *overrides])
    plant = Plant(sc)
    plant.lock_winch(True)
    plant.step(SETTLE_S)
    airspeed = plant.truth().airspeed_mps
    plant.set_pitch_setpoint(math.radians(to_deg))
    t0, span = plant.t, to_deg - from_deg
    t10 = t90 = math.nan
    peak, err5, max_elev = -math.inf, math.nan, 0.0
    while plant.t < t0 + AFTER_S - 1e-9:
        plant.step(TICK_S)
        tr = plant.truth()
        frac = (math.degrees(tr.pitch_rad) - from_deg) / span
        dt = plant.t - t0
        if math.isnan(t10) and frac >= 0.1:
            t10 = dt
        if math.isnan(t90) and frac >= 0.9:
            t90 = dt
        peak = max(peak, frac)
        max_elev = max(max_elev, abs(tr.surfaces_rad[0]))
        if math.isnan(err5) and dt >= 5.0 - 1e-9:
            err5 = to_deg - math.degrees(tr.pitch_rad)
    return StepResponse(wind_mps=wind_mps, airspeed_mps=airspeed, from_deg=from_deg, to_deg=to_deg,
                        rise_time_s=t90 - t10, overshoot_pct=max(0.0, (peak - 1.0) * 100.0),
                        error_at_5s_deg=err5, max_elevator_rad=max_elev)


@dataclass(frozen=True)
class ReelOutHold:
    scenario: str
    to_deg: float
    reel_out_speed_mps: float        # at the end of the 30 s after the step
    max_error_deg: float             # |set-point - pitch| from 5 s after the step, with authority left
    max_error_saturated_deg: float   # the same while the elevator is at its limit
    saturated_fraction: float
    slack: bool


def steady_reel_out(scenario: str, pitch_deg: float, seconds: float):
    """The plant alone at a scenario's wind and gear, reeling out at its controller.deploy_current_a (the
    Figure 10.8 law on the true motor speed) at pitch_deg until the flight is steady; (plant, tick)."""
    sc = load_scenario(scenario, ['sim.start=airborne', f'glider.pitch_setpoint_deg={pitch_deg}'])
    plant = Plant(sc)
    w = sc.winch_params().main
    i_set = float(sc.controller['cycle']['deploy_current_a'])

    def tick():
        tr = plant.truth()
        v = max(0.0, w.k_e_vs_per_rad * tr.motor_speed_radps - i_set * w.resistance_ohm)   # Figure 10.8
        plant.set_pulses(1500.0 + 500.0 * min(1.0, v / tr.battery_voltage_v), 1500.0)
        plant.step(TICK_S * 2)
        return plant.truth()

    while plant.t < seconds:
        tick()
    return plant, tick


def reel_out_hold(scenario: str, steps_deg: Sequence[float] = (18.0, 20.0), settle_s: float = 60.0) -> list:
    """A steady 20 deg reel-out whose set-point steps through steps_deg, 30 s each: the pitch error from
    5 s after each step, split by whether the elevator had authority left."""
    plant, tick = steady_reel_out(scenario, 20.0, settle_s)
    lim = plant.gains.surface_limit_rad
    out = []
    for to_deg in steps_deg:
        plant.set_pitch_setpoint(math.radians(to_deg))
        t_step, worst, worst_sat, sat, n, slack = plant.t, 0.0, 0.0, 0, 0, False
        while plant.t < t_step + AFTER_S * 3 - 1e-9:
            tr = tick()
            if plant.t - t_step < 5.0:
                continue
            slack |= bool(tr.events & 1)
            n += 1
            err = abs(math.degrees(tr.pitch_setpoint_rad - tr.pitch_rad))
            if abs(tr.surfaces_rad[0]) >= lim - 1e-6:
                sat, worst_sat = sat + 1, max(worst_sat, err)
            else:
                worst = max(worst, err)
        out.append(ReelOutHold(scenario, to_deg, tr.cable_speed_mps, worst, worst_sat, sat / n, slack))
    return out
