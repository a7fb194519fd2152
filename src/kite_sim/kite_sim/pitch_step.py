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
