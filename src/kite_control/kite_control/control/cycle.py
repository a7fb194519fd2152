"""AUTO and ADAPTIVE: Figure 6.1's relay turning reel-out into reel-in at the cable-length limits, AUTO with
the thesis's own set-points (Figure 6.4: 20 deg out, 1 deg in) and ADAPTIVE with the ones it chooses from
the estimated state (adaptive.py). Each turn resets the drives' loops (10.3.3)."""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Tuple

from kite_control.control.adaptive import AdaptivePolicy, PitchSlew
from kite_control.control.drives import Drives
from kite_control.control.glider import GliderInfo
from kite_control.control.relay import LengthRelay, pitch_schedule
from kite_control.control.settings import ControllerSettings
from kite_control.estimation.base import StateEstimate
from kite_model.contract import MODE_ADAPTIVE, PHASE_NONE, PHASE_REEL_OUT


@dataclass
class SetPoints:
    """What the cycle runs now (ADAPTIVE changes them every tick; AUTO's are the settings)."""
    deploy_current_a: float
    retrieve_current_a: float
    pitch_deploy_rad: float
    pitch_retrieve_rad: float

    @classmethod
    def of(cls, s: ControllerSettings) -> 'SetPoints':
        c = s.cycle
        return cls(c.deploy_current_a, c.retrieve_current_a, c.pitch_deploy_rad, c.pitch_retrieve_rad)


class Cycle:
    def __init__(self, settings: ControllerSettings, drives: Drives):
        self.s, self.drives = settings, drives
        self.relay = LengthRelay(settings.cycle.cable_min_m, settings.cycle.cable_max_m)
        self.adaptive = AdaptivePolicy(settings.adaptive, settings.winch, settings.limits, settings.cycle)
        self.slew = PitchSlew(settings.adaptive.pitch_rate_rad_per_s)
        self.now = SetPoints.of(settings)
        self.phase = PHASE_NONE
        self.reeling_in = False    # ADAPTIVE: the reel-in's brake has handed over to the speed loop
        self.airspeed_low = False  # ADAPTIVE: the airspeed lowers its pitch or brakes its reel-out (LIMIT_AIRSPEED_LOW)

    def carry_over(self, old: 'Cycle') -> None:
        """A set-point change rebuilds the cycle: its phase, what ADAPTIVE learned and runs now are kept."""
        self.phase, self.reeling_in, self.now = old.phase, old.reeling_in, old.now
        self.relay.phase, self.slew.base = old.relay.phase, old.slew.base
        self.adaptive.wind, self.adaptive.pitch_in_rad = old.adaptive.wind, old.adaptive.pitch_in_rad

    def relay_max(self, mode: int) -> float:
        a = self.s.adaptive
        return a.cable_max_m if mode == MODE_ADAPTIVE and a.cable_max_m > 0.0 else self.s.cycle.cable_max_m

    def start(self, mode: int, cable_length_m: float) -> int:
        self.relay.cable_max_m = self.relay_max(mode)
        self.phase = self.relay.start(cable_length_m)
        return self.phase

    def reset_loops(self) -> None:
        self.drives.reset()
        self.adaptive.start_phase()

    def step(self, mode: int, dt: float, st: StateEstimate, glider: Optional[GliderInfo],
             last_pitch: float) -> Tuple[float, float, float, bool]:
        """(main V, storage V, pitch, whether the phase turned this tick)."""
        self.relay.cable_max_m = self.relay_max(mode)
        phase = self.relay.update(st.cable_length_m)
        a = self.s.adaptive
        if mode == MODE_ADAPTIVE and a.speed_lead_s > 0.0:
            # the estimate lags (the lag filters' delay): its acceleration extrapolates the speed, so the
            # steady-law feedforwards do not fight a reversing drum
            v = st.cable_speed_mps + st.cable_accel_mps2 * a.speed_lead_s
            st = replace(st, cable_speed_mps=v, motor_speed_radps=v * self.s.winch.winch_ratio_per_m)
        turned = phase != self.phase
        if turned:
            self.phase, self.reeling_in = phase, False
            self.reset_loops()
        if mode == MODE_ADAPTIVE:
            vm, vs, pitch = self._adaptive(dt, st, glider, last_pitch)
        else:
            self.now = SetPoints.of(self.s)
            vm, vs, pitch = self._drive(dt, st, pitch_schedule(phase, self.now.pitch_deploy_rad,
                                                               self.now.pitch_retrieve_rad))   # Figure 6.4
        return vm, vs, pitch, turned

    def _drive(self, dt: float, st: StateEstimate, pitch: float, hold: bool = False) -> Tuple[float, float, float]:
        if self.phase == PHASE_REEL_OUT:
            return (self.drives.deploy(st, self.now.deploy_current_a, clamp_at_zero=not hold),
                    self.drives.storage(st, dt), pitch)
        return self.drives.retrieve(st, dt, self.now.retrieve_current_a), self.drives.storage(st, dt), pitch

    def _adaptive(self, dt: float, st: StateEstimate, glider: Optional[GliderInfo],
                  last_pitch: float) -> Tuple[float, float, float]:
        ad, w, now = self.adaptive, self.s.winch, self.now
        ad.wind.update(glider, st.cable_length_m, st.cable_speed_mps, dt)
        if self.phase == PHASE_REEL_OUT:
            now.deploy_current_a = ad.reel_out_current_a(st.cable_speed_mps, glider)
        elif not self.reeling_in and st.cable_speed_mps > self.s.adaptive.brake_speed_mps:
            # the reel-in begins by braking the drum at the peak current (this still generates) while the pitch
            # comes down at its slew rate: at the reel-in current alone the unloaded drum overruns the glider. Down
            # to the first reel-in pitch at most: a trim wound up by a slack reel-in pulls as hard as the brake holds
            pitch = self.slew.step(min(ad.pitch_in_rad, self.s.adaptive.pitch_retrieve_rad), last_pitch, dt)
            ad.reel_in_loop.reset(self.s.adaptive.reel_in_current_max_a)   # bumpless hand-over to the speed loop
            v = w.k_e_vs_per_rad * st.motor_speed_radps - w.resistance_ohm * self.s.limits.main_current_peak_a
            return v, self.drives.storage(st, dt), pitch
        else:
            self.reeling_in = True     # the brake is over for this reel-in, even if the drum slows again
            now.retrieve_current_a = ad.reel_in_current_a(st.cable_speed_mps, st.battery_voltage_v, dt, glider,
                                                          st.cable_length_m)
            now.pitch_retrieve_rad = ad.trim_reel_in_pitch(st.tension_n, glider, dt)
        now.pitch_deploy_rad = ad.pitch_out_rad()
        pitch = pitch_schedule(self.phase, now.pitch_deploy_rad, now.pitch_retrieve_rad)   # Figure 6.4
        guarded = ad.airspeed_guard(pitch, glider)
        braking = self.phase == PHASE_REEL_OUT and ad.airspeed_brake_a > 0.0     # the reel-out's airspeed brake
        self.airspeed_low = guarded < pitch or braking
        pitch = self.slew.step(guarded, last_pitch, dt)
        if self.phase == PHASE_REEL_OUT and st.motor_speed_radps < 0.0:
            # still reeling in after the switch: only the turn's small pull (V = back emf - R i, eq 3.25), so the
            # glider's pull reverses the drum (Figure 10.8's 0 V would brake it against the glider), and the tension
            # stays above Table 7.5's 5 N while the pitch comes up
            i_turn = self.s.adaptive.turn_tension_n / w.tension_per_amp_n_per_a      # eq 3.24
            return (w.k_e_vs_per_rad * st.motor_speed_radps - w.resistance_ohm * i_turn, self.drives.storage(st, dt),
                    pitch)
        # the airspeed brake holds the drum below 0 V too: at Figure 10.8's 0 V the current is only the back emf's,
        # and it falls with the speed it should stop
        return self._drive(dt, st, pitch, hold=braking)
