"""ADAPTIVE's reel-in spoiler: thesis 5.3 (Experiments 2-5), spoilers let the cable be retrieved fast
"without the glider travelling too far upwind of the ground station".

Why it is needed: at the reel-in's low tension the glider glides. Its lift-to-drag ratio (about 13 at
the reel-in's angle of attack) carries it upwind faster than the drum takes in cable, over the winch
to the upwind side, and the next reel-out's pitch-up then meets a tailwind: slack, stall
(docs/perf/controller.md). The spoiler (lift x (1 - s), drag x (1 + s), thesis 5.3) brings the ratio
down toward 6, at which a free glide at the drum's ~4 m/s holds the tether's angle.

While ADAPTIVE reels in (after the turn's brake), with theta = acos(h / L) the tether's angle from
the vertical (height above the winch over cable paid out):
    s = spoiler.fraction + spoiler.gain_per_rad * (spoiler.angle_ref_rad - theta)
more spoiler as the glider nears the zenith. The spoiler also takes lift the wing may need, so s is
capped by the airspeed: s <= spoiler.per_mps * (airspeed - spoiler.airspeed_min_mps).
It moves at spoiler.rate_per_s, and retracts at that rate in every other phase and mode, and
when the autopilot's telemetry is missing.
"""
from __future__ import annotations

import math
from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.settings import SpoilerSettings


def tether_angle_rad(glider: GliderInfo, cable_length_m: float) -> float:
    """The tether's angle from the vertical, straight-tether geometry: acos(h / L)."""
    return math.acos(max(-1.0, min(1.0, glider.relative_altitude_m / cable_length_m)))


class SpoilerLaw:
    def __init__(self, settings: SpoilerSettings):
        self.s = settings
        self.fraction = 0.0

    def target(self, glider: Optional[GliderInfo], cable_length_m: float) -> float:
        s = self.s
        if s.fraction <= 0.0 or glider is None or not glider.link_ok or cable_length_m <= 1.0:
            return 0.0
        theta = tether_angle_rad(glider, cable_length_m)
        want = s.fraction + s.gain_per_rad * (s.angle_ref_rad - theta)
        cap = s.per_mps * (glider.airspeed_mps - s.airspeed_min_mps)
        return max(0.0, min(1.0, want, cap))

    def update(self, reeling_in: bool, glider: Optional[GliderInfo], cable_length_m: float, dt_s: float) -> float:
        want = self.target(glider, cable_length_m) if reeling_in else 0.0
        step = self.s.rate_per_s * dt_s
        self.fraction = max(self.fraction - step, min(self.fraction + step, want))
        return self.fraction
