"""VFR_HUD -> airspeed, ground speed, climb rate and heading in GliderState."""
from __future__ import annotations

import math


def handle(msg, ctx, now_s: float) -> set:
    if not all(math.isfinite(v) for v in (msg.airspeed, msg.groundspeed, msg.climb)):
        ctx.rejected('VFR_HUD', 'non-finite speed')
        return set()
    g = ctx.glider
    g.airspeed_mps, g.groundspeed_mps, g.climb_rate_mps = msg.airspeed, msg.groundspeed, msg.climb
    g.heading_deg = float(msg.heading)
    return {'state'}
