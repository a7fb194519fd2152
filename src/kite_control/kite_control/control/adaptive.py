"""ADAPTIVE: set-points chosen from the estimated state, so that one tuning serves many winds.

Reel-out. The glider's pull falls with reel-out speed, T ~ T0 (1 - v/v')^2 (T0 ~ v_w^2, v' ~ v_w:
quasi-steady, the effective wind along the tether), and T*v is largest at v = v'/3 (Loyd's
ratio). There T = 4 T0/9 and v^2 = v'^2/9, so T/v^2 = 4 T0/v'^2 does not depend on the wind: the
winch that brakes with T = c*v^2 runs at the optimal speed in every wind with one c. The current
that makes that tension is |i| = c v^2 / (k K_t) (eq 3.24 at steady speed), and Figure 10.8's
law turns it into the main voltage. Higher speed and lower current also raise the motor's
efficiency, 1 - R|i|/(K_e omega), which is why the gain over AUTO is larger electrically.
Reel-in. The cheapest retrieval is a fast one at low tension: a speed loop holds the reel-in speed
(capped below what the measured battery voltage can drive) with the current limited, and the
glider's pitch is trimmed by a loop on the measured tension (integral; proportional below the
target) so the tether pulls the target tension — lower pitch when the tension is higher (stronger
wind), higher when it sags toward slack; the trimmed pitch carries over to the next cycle. Near
the ground the pitch is raised in proportion.
A spoiler keeps the reel-in from carrying the glider over the winch (spoiler.py, thesis 5.3).
Reel-out length: ADAPTIVE's relay reels out to adaptive.cable_max_m (longer than AUTO's 160 m in the
thesis scenarios: the turns are where the cycle loses, so fewer turns per metre of reel-out).
Wind is estimated from the autopilot's airspeed and the reel speed (WindEstimate), for the
reel-out pitch schedule and the status.
"""
from __future__ import annotations

import math
from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.pi import PI
from kite_control.control.settings import AdaptiveSettings, CycleSettings, LimitSettings
from kite_control.control.tension_spread import TensionSpread
from kite_model.winch_settings import WinchSettings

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
    def __init__(self, adaptive: AdaptiveSettings, winch: WinchSettings, limits: LimitSettings,
                 cycle: CycleSettings):
        self.s, self.winch, self.limits = adaptive, winch, limits
        self.pitch_max_rad = cycle.pitch_deploy_rad      # the reel-in trim never pitches above AUTO's reel-out
        self.wind = WindEstimate(adaptive.wind_default_mps)
        self.reel_in_loop = PI(adaptive.speed_kp_a_per_mps, adaptive.speed_ki_a_per_m,
                               adaptive.min_current_a, adaptive.reel_in_current_max_a)
        self.pitch_in_rad = adaptive.pitch_retrieve_rad
        self.target_speed_mps = 0.0
        self.airspeed_brake_a = 0.0      # what the reel-out's airspeed brake adds now, A
        self.spread = TensionSpread()

    def start_phase(self) -> None:
        """Every phase change restarts the speed loop (10.3.3); the learned reel-in pitch and spread are kept."""
        self.reel_in_loop.reset(self.s.min_current_a)
        self.spread.start()

    def retrieve_tension_n(self) -> float:
        """The reel-in tension target: the set-point plus a margin of the tension's own spread (turbulence), below
        what the reel-in current can pull with room to spare: a trim holding a tension the drive cannot overcome
        stands the drum still (eq 3.24 at steady speed: T = k K_t i)."""
        s = self.s
        pull_n = self.winch.tension_per_amp_n_per_a * s.reel_in_current_max_a
        return min(s.retrieve_tension_n + s.retrieve_margin_sigmas * self.spread.spread_n,
                   s.retrieve_tension_share * pull_n)

    def reel_out_current_a(self, cable_speed_mps: float, glider: Optional[GliderInfo] = None) -> float:
        """|i| = c v^2 / (k K_t) (eq 3.24 at steady speed): the tension-speed law that holds Loyd's ratio in any
        wind; plus a brake in proportion to the airspeed's deficit below reel_out_airspeed_mps (the glider's
        apparent wind is the wind less the pay-out speed: in a light wind the law would pay out into a stall)."""
        s, w = self.s, self.winch
        v = max(0.0, cable_speed_mps)
        self.target_speed_mps = v
        i = s.tension_per_speed2 * v * v / w.tension_per_amp_n_per_a
        self.airspeed_brake_a = 0.0
        if glider is not None and glider.link_ok and glider.airspeed_mps > 0.0:
            self.airspeed_brake_a = s.reel_out_airspeed_gain_a_per_mps * max(0.0, s.reel_out_airspeed_mps -
                                                                              glider.airspeed_mps)
        i += self.airspeed_brake_a
        return max(s.min_current_a, min(self.limits.main_current_peak_a, i))

    def reel_in_current_a(self, cable_speed_mps: float, battery_voltage_v: float, dt_s: float,
                          glider: Optional[GliderInfo] = None, cable_length_m: float = 0.0) -> float:
        """Speed loop: more reel-in current while slower than the target speed (speeds negative)."""
        s, w, v_lim = self.s, self.winch, self.limits.main_voltage_max_v
        v_battery = battery_voltage_v if battery_voltage_v > 1.0 else v_lim
        v_max = 0.9 * min(v_battery, v_lim) / (w.k_e_vs_per_rad * w.winch_ratio_per_m)
        self.target_speed_mps = -min(s.reel_in_speed_mps, v_max) * self.over_winch_factor(glider, cable_length_m)
        return self.reel_in_loop.update(cable_speed_mps - self.target_speed_mps, dt_s)

    def over_winch_factor(self, glider: Optional[GliderInfo], cable_length_m: float) -> float:
        """The reel-in's share of its speed the tether's angle allows: reeling in tilts the lift upwind by
        atan(v / v_w), which carries a glider whose lift-to-drag ratio exceeds v_w / v over the winch; so the
        reel-in slows as the tether nears the vertical (1 at reel_in_angle_full_rad, 0 at reel_in_angle_stop_rad)
        and the glider's drag and weight take it back downwind."""
        s = self.s
        if glider is None or not glider.link_ok or cable_length_m <= 1.0:
            return 1.0
        theta = math.acos(max(-1.0, min(1.0, glider.relative_altitude_m / cable_length_m)))
        span = max(1e-6, s.reel_in_angle_full_rad - s.reel_in_angle_stop_rad)
        return max(0.0, min(1.0, (theta - s.reel_in_angle_stop_rad) / span))

    def trim_reel_in_pitch(self, tension_n: float, glider: Optional[GliderInfo], dt_s: float) -> float:
        """The reel-in pitch trim: an integral, down while the tension is above its target and up while below (a
        spoiled wing that sinks faster than the drum reels in unloads the tether), plus a proportional part below it."""
        s = self.s
        self.spread.update(tension_n, dt_s)
        target_n = self.retrieve_tension_n()
        # no faster down than up (the tension cannot sag below 0): the pull right after the brake would wind
        # the pitch to its floor within a second, and the tether then goes slack
        error_n = min(tension_n - target_n, target_n)
        self.pitch_in_rad -= s.pitch_trim_rad_per_n_s * error_n * dt_s
        self.pitch_in_rad = max(s.pitch_min_rad, min(self.pitch_max_rad, self.pitch_in_rad))
        # the integral alone raises the pitch too slowly once the tension falls through its target (the drum at
        # its voltage limit cannot outrun a glider that dives at the winch): the proportional part acts at once
        p = self.pitch_in_rad + s.pitch_trim_kp_rad_per_n * max(0.0, target_n - tension_n)
        if glider is not None and glider.relative_altitude_m < s.min_altitude_m:
            p += math.radians(1.0) * (s.min_altitude_m - glider.relative_altitude_m)
        return max(s.pitch_min_rad, min(self.pitch_max_rad, p))

    def airspeed_guard(self, pitch_rad: float, glider: Optional[GliderInfo]) -> float:
        """Lower the pitch set-point while the airspeed is below min_airspeed_mps: a pitch-up at the
        reel-in -> reel-out turn trades the glider's speed for height, and below 15 m/s it stalls."""
        s = self.s
        if glider is None or not glider.link_ok or glider.airspeed_mps <= 0.0:
            return pitch_rad
        deficit = s.min_airspeed_mps - glider.airspeed_mps
        if deficit <= 0.0:
            return pitch_rad
        return max(s.pitch_min_rad, pitch_rad - s.airspeed_gain_rad_per_mps * deficit)

    def pitch_out_rad(self) -> float:
        s = self.s
        p = s.pitch_deploy_rad + s.pitch_deploy_slope_rad_per_mps * (self.wind.wind_mps - WIND_REF_MPS)
        return max(s.pitch_min_rad, min(0.6, p))


class PitchSlew:
    """ADAPTIVE's pitch set-point slew-limited: a step unloads the tether faster than the drum stops (thesis 4.3:
    pitch inputs changed "smoothly and sufficiently slowly"). A mode's first step starts from the glider's pitch."""

    def __init__(self, rate_rad_per_s: float):
        self.rate = rate_rad_per_s
        self.base: Optional[float] = None

    def start(self, glider: Optional[GliderInfo]) -> None:
        self.base = glider.pitch_rad if glider is not None else None

    def step(self, pitch: float, last_pitch: float, dt: float) -> float:
        step = self.rate * dt
        last = last_pitch if self.base is None else self.base
        self.base = None
        return min(last + step, max(last - step, pitch))
