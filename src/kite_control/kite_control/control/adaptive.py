"""ADAPTIVE: set-points chosen from the estimated state, so one tuning serves 18-28 m/s.

Reel-out: the tether delivers T*v with T ~ (v_w cos(beta) - v)^2 (quasi-steady pendulum, wind
v_w, tether elevation beta), maximal at v = v_w cos(beta) / 3 (Loyd's ratio). So the reel-out
current is not fixed (as AUTO's 20 or 25 A) but is what a slow speed loop needs to hold
v = adaptive_speed_ratio * v_w * cos(beta); the main voltage follows from Figure 10.8's law.
Reel-in: the cheapest retrieval pulls with a low, fixed tension (current = T/(k*K_t), eq 3.24
at steady speed) while the glider's pitch is lowered with the wind (the thesis's own finding:
-3 deg at 22 m/s, -5 deg at 25 m/s, Table 6.4) and raised again near the ground.
Wind is estimated from the autopilot's airspeed and the reel speed (see WindEstimate).
"""
from __future__ import annotations

import math
from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.pi import PI
from kite_control.control.settings import ControllerSettings

WIND_REF_MPS = 22.0   # the schedules' reference wind (the thesis's baseline)


class WindEstimate:
    """v_w from airspeed v_a, reel speed v and elevation beta, assuming the glider moves along the
    tether: v_a^2 = v_w^2 - 2 v_w v cos(beta) + v^2  =>  v_w = v cos(beta) + sqrt(v_a^2 - v^2 sin^2(beta)).
    Low-passed with a 5 s time constant: the cycle, not the gust, sets the set-points."""

    def __init__(self, default_mps: float, time_constant_s: float = 5.0):
        self.wind_mps = default_mps
        self.elevation_rad = math.radians(30.0)
        self.tau = time_constant_s
        self.seen = False

    def update(self, glider: Optional[GliderInfo], cable_length_m: float, cable_speed_mps: float,
               dt_s: float) -> float:
        if glider is None or not glider.link_ok or glider.airspeed_mps <= 0.0 or cable_length_m <= 1.0:
            return self.wind_mps
        sin_b = max(0.0, min(1.0, glider.relative_altitude_m / cable_length_m))
        beta = math.asin(sin_b)
        v = cable_speed_mps
        disc = glider.airspeed_mps ** 2 - (v * sin_b) ** 2
        w = v * math.cos(beta) + math.sqrt(max(0.0, disc))
        a = 1.0 if not self.seen else min(1.0, dt_s / self.tau)
        self.wind_mps += (w - self.wind_mps) * a
        self.elevation_rad += (beta - self.elevation_rad) * a
        self.seen = True
        return self.wind_mps


class AdaptivePolicy:
    def __init__(self, settings: ControllerSettings):
        self.s = settings
        self.wind = WindEstimate(settings.adaptive_wind_default_mps)
        self.speed_loop = PI(settings.adaptive_speed_kp_a_per_mps, settings.adaptive_speed_ki_a_per_m,
                             settings.adaptive_min_deploy_current_a, settings.main_current_peak_a)
        self.target_speed_mps = 0.0

    def start_phase(self) -> None:
        """Every phase change restarts the reel-out loop from AUTO's deploy current (10.3.3)."""
        self.speed_loop.reset(self.s.deploy_current_a)

    def reel_out_current_a(self, cable_speed_mps: float, dt_s: float) -> float:
        """Magnitude of the reel-out current: more braking when faster than the target."""
        self.target_speed_mps = (self.s.adaptive_speed_ratio * self.wind.wind_mps
                                 * math.cos(self.wind.elevation_rad))
        return self.speed_loop.update(cable_speed_mps - self.target_speed_mps, dt_s)

    def reel_in_current_a(self) -> float:
        """eq 3.24 at steady speed: tension T = k*K_t*|i| holds the tether at the target."""
        k = self.s.winch_ratio_per_m
        return self.s.adaptive_retrieve_tension_n / (k * self.s.motor_k_t_nm_per_a)

    def pitch_out_rad(self) -> float:
        s = self.s
        p = s.adaptive_pitch_deploy_rad + s.adaptive_pitch_deploy_slope_rad_per_mps * (self.wind.wind_mps
                                                                                     - WIND_REF_MPS)
        return max(s.adaptive_pitch_min_rad, min(0.6, p))

    def pitch_in_rad(self, glider: Optional[GliderInfo]) -> float:
        s = self.s
        p = s.adaptive_pitch_retrieve_rad + s.adaptive_pitch_retrieve_slope_rad_per_mps * (self.wind.wind_mps
                                                                                         - WIND_REF_MPS)
        if glider is not None and glider.relative_altitude_m < s.adaptive_min_altitude_m:
            # near the ground: pitch up in proportion, 1 deg per m below the floor
            p += math.radians(1.0) * (s.adaptive_min_altitude_m - glider.relative_altitude_m)
        return max(s.adaptive_pitch_min_rad, min(s.pitch_deploy_rad, p))
