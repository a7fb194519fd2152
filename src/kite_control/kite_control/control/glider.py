"""What the controller knows of the glider (from /glider/state and /glider/link), plain Python."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class GliderInfo:
    t_s: float                    # time of the telemetry, s (controller clock)
    link_ok: bool                 # autopilot heartbeat within the bridge's timeout
    relative_altitude_m: float    # height above the winch, m
    airspeed_mps: float           # VFR_HUD airspeed, m/s
    pitch_rad: float = 0.0

    def on_ground(self, ground_altitude_m: float) -> bool:
        return self.relative_altitude_m < ground_altitude_m
