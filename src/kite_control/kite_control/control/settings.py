"""The controller's set-points and limits: one dataclass, units in the names, each with a range.

Loadable from a scenario's `controller:` section (keys as the field names; a pitch may also be
given in degrees as `<name>_deg` in place of `<name>_rad`) and from ROS parameters
(param_specs() gives the ParamSpecs the node declares, with the same names and ranges).
"""
from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, Dict, List, Mapping

from kite_common.params import ParamSpec, check


def _f(default, description: str, lo=None, hi=None):
    return field(default=default, metadata={'description': description, 'min': lo, 'max': hi})


DEG = math.pi / 180.0


@dataclass(frozen=True)
class ControllerSettings:
    control_rate_hz: float = _f(50.0, 'rate of /winch/command, Hz', 1.0, 500.0)
    # launch (Figure 10.3)
    launch_time_s: float = _f(20.0, 'launch profile total time tTot, s (field-tunable)', 6.5, 300.0)
    pitch_launch_rad: float = _f(10 * DEG, 'pitch set-point during launch, rad', -0.5, 0.6)
    # deploy (Figure 10.8) and storage PI (10.3.2); 15 A, not the thesis's 20: at 20 A the default winch (chain
    # gear, storage drum) holds the Aerosonde at its 0 V point in 22 m/s and generates nothing (docs/sim.md)
    deploy_current_a: float = _f(15.0, 'reel-out main current set-point magnitude, A (main current = -this)',
                                 0.0, 40.0)
    storage_current_a: float = _f(4.0, 'storage drum current set-point magnitude, A (reel-in torque)', 0.0, 10.0)
    storage_kp_v_per_a: float = _f(0.1, 'storage current PI proportional gain, V/A', 0.0, 10.0)
    storage_ki_v_per_as: float = _f(2.0, 'storage current PI integral gain, V/(A*s)', 0.0, 100.0)
    # retrieve (10.3.3)
    retrieve_current_a: float = _f(5.0, 'reel-in main current set-point magnitude, A (main current = -this)',
                                   0.0, 40.0)
    retrieve_kp_v_per_a: float = _f(0.05, 'retrieve current PI proportional gain, V/A', 0.0, 10.0)
    retrieve_ki_v_per_as: float = _f(1.0, 'retrieve current PI integral gain, V/(A*s)', 0.0, 100.0)
    # relay and pitch schedule (Chapter 6, Figures 6.1-6.4)
    cable_min_m: float = _f(80.0, 'relay: switch to reel-out at this cable length, m', 1.0, 2000.0)
    cable_max_m: float = _f(160.0, 'relay: switch to reel-in at this cable length, m', 1.0, 2000.0)
    pitch_deploy_rad: float = _f(20 * DEG, 'pitch set-point while reeling out, rad', -0.5, 0.6)
    pitch_retrieve_rad: float = _f(1 * DEG, 'pitch set-point while reeling in, rad', -0.5, 0.6)
    # hard limits, every mode
    cable_hard_min_m: float = _f(10.0, 'hard minimum cable length: no reel-in below, m', 0.0, 2000.0)
    cable_hard_max_m: float = _f(450.0, 'hard maximum cable length: no pay-out above, m', 1.0, 2000.0)
    main_current_peak_a: float = _f(29.0, 'main drive peak current, A (Table 6.3), where the driver trips; the '
                                    'limits stay main_current_margin_a below it', 1.0, 60.0)
    main_current_cont_a: float = _f(12.5, 'main drive continuous (rms, I^2 t) current limit, A', 1.0, 60.0)
    thermal_time_constant_s: float = _f(900.0, 'time constant of the I^2 t (rms) current filter, s (the driver\'s '
                                        'heating model has 900 s)', 1.0, 7200.0)
    tension_margin_n: float = _f(5.0, 'tension margin above zero: below it the winch stops pulling, N',
                                 0.0, 500.0)
    main_voltage_max_v: float = _f(24.0, 'main drive voltage limit (and never above the battery), V', 0.0, 48.0)
    storage_voltage_max_v: float = _f(12.0, 'storage drive voltage limit outside launch, V', 0.0, 24.0)
    storage_overdrive_v: float = _f(24.0, 'storage drive voltage limit during launch (overdrive), V', 0.0, 48.0)
    # safe reactions
    estimate_timeout_s: float = _f(0.5, '/winch/state older than this is stale: FAULT, s', 0.02, 10.0)
    invalid_timeout_s: float = _f(2.0, '/winch/state flagged not valid for longer than this: FAULT, s', 0.0, 60.0)
    glider_timeout_s: float = _f(3.0, '/glider/state older than this counts as a lost link, s', 0.1, 60.0)
    ground_altitude_m: float = _f(2.0, 'glider below this height above the winch is on the ground, m',
                                  0.0, 100.0)
    launch_max_cable_m: float = _f(60.0, 'LAUNCH refused with more cable paid out than this, m', 0.0, 2000.0)
    require_autopilot: bool = field(default=True, metadata={
        'description': 'refuse flying modes without a live autopilot link (false: field day 1, no autopilot)'})
    # winch model used by the laws (thesis Table 5.2 / 6.3, eq 9.4)
    motor_resistance_ohm: float = _f(0.177, 'main motor armature resistance R, ohm', 0.01, 5.0)
    motor_k_e_vs_per_rad: float = _f(0.0491, 'main motor back-emf constant K_e, V*s/rad', 0.001, 1.0)
    motor_k_t_nm_per_a: float = _f(0.0491, 'main motor torque constant K_t, N*m/A', 0.001, 1.0)
    gear_ratio: float = _f(48.0 / 14.0, 'main drive gear ratio GR (motor revs per capstan rev)', 0.5, 20.0)
    capstan_radius_m: float = _f(0.021, 'capstan radius CR, m', 0.005, 0.2)
    # ADAPTIVE
    adaptive_tension_per_speed2: float = _f(9.0, 'ADAPTIVE reel-out law T = c*v^2: c, N*s^2/m^2', 0.1, 100.0)
    adaptive_min_current_a: float = _f(2.0, 'ADAPTIVE lowest main current magnitude, A', 0.0, 40.0)
    adaptive_reel_in_speed_mps: float = _f(4.1, 'ADAPTIVE reel-in speed target, m/s', 0.1, 20.0)
    adaptive_reel_in_current_max_a: float = _f(10.0, 'ADAPTIVE highest reel-in current, A', 0.0, 40.0)
    adaptive_speed_kp_a_per_mps: float = _f(3.0, 'ADAPTIVE reel-in speed loop gain, A per m/s', 0.0, 100.0)
    adaptive_speed_ki_a_per_m: float = _f(3.0, 'ADAPTIVE reel-in speed loop integral gain, A per m', 0.0, 100.0)
    adaptive_pitch_deploy_rad: float = _f(27 * DEG, 'ADAPTIVE reel-out pitch at 22 m/s, rad (alpha stays below '
                                          'the aero model\'s 17 deg)', -0.5, 0.6)
    adaptive_pitch_deploy_slope_rad_per_mps: float = _f(0.0, 'ADAPTIVE reel-out pitch change per m/s of wind',
                                                        -0.2, 0.2)
    adaptive_pitch_retrieve_rad: float = _f(2 * DEG, 'ADAPTIVE first reel-in pitch (then trimmed), rad',
                                            -0.5, 0.6)
    adaptive_pitch_gain_rad_per_ns: float = _f(0.003, 'ADAPTIVE reel-in pitch trim per N of tension error '
                                               'per s, rad/(N*s)', 0.0, 0.1)
    adaptive_retrieve_tension_n: float = _f(12.0, 'ADAPTIVE reel-in tension target of the pitch trim, N',
                                            0.0, 500.0)
    adaptive_pitch_rate_rad_per_s: float = _f(0.1, 'ADAPTIVE pitch set-point slew rate limit, rad/s '
                                              '(a step from 20 deg down drops the tether slack)', 0.01, 10.0)
    adaptive_brake_speed_mps: float = _f(-0.5, 'ADAPTIVE reel-in starts at the peak current (through zero speed) '
                                         'until the cable speed is below this, m/s (+ pay-out)', -5.0, 10.0)
    adaptive_speed_lead_s: float = _f(0.0, 'ADAPTIVE: speed estimate extrapolated by its acceleration this '
                                      'far ahead (the estimator delay), s', 0.0, 1.0)
    adaptive_min_airspeed_mps: float = _f(19.0, 'ADAPTIVE: below this airspeed the pitch set-point is lowered '
                                          '(stall at 15 m/s), m/s', 0.0, 60.0)
    adaptive_airspeed_gain_rad_per_mps: float = _f(0.05, 'ADAPTIVE pitch reduction per m/s below '
                                                   'adaptive_min_airspeed_mps, rad/(m/s)', 0.0, 1.0)
    adaptive_pitch_min_rad: float = _f(-6 * DEG, 'ADAPTIVE lowest pitch set-point, rad', -0.5, 0.6)
    adaptive_min_altitude_m: float = _f(25.0, 'ADAPTIVE: below this height the reel-in pitch is raised, m',
                                        0.0, 500.0)
    adaptive_cable_max_m: float = _f(250.0, 'ADAPTIVE relay: reel-in once the cable reaches this (in place of '
                                     'cable_max_m; 0: cable_max_m), m', 0.0, 2000.0)
    # ADAPTIVE reel-in spoiler (spoiler.py, thesis 5.3)
    adaptive_spoiler_fraction: float = _f(0.35, 'ADAPTIVE reel-in spoiler at the reference tether angle, 0-1 '
                                          '(0: no spoiler, e.g. a glider without one)', 0.0, 1.0)
    adaptive_spoiler_gain_per_rad: float = _f(3.0, 'ADAPTIVE reel-in spoiler added per rad of tether angle '
                                              'below adaptive_spoiler_angle_ref_rad, 1/rad', 0.0, 50.0)
    adaptive_spoiler_angle_ref_rad: float = _f(0.35, 'ADAPTIVE reel-in spoiler reference tether angle from the '
                                               'vertical, rad', 0.0, 1.5)
    adaptive_spoiler_airspeed_min_mps: float = _f(17.0, 'ADAPTIVE: no spoiler at or below this airspeed '
                                                  '(its lift is needed), m/s', 0.0, 60.0)
    adaptive_spoiler_per_mps: float = _f(0.15, 'ADAPTIVE: spoiler allowed per m/s of airspeed above '
                                         'adaptive_spoiler_airspeed_min_mps, 1/(m/s)', 0.0, 10.0)
    adaptive_spoiler_rate_per_s: float = _f(0.2, 'ADAPTIVE spoiler slew rate, fraction per s', 0.01, 10.0)
    adaptive_wind_default_mps: float = _f(22.0, 'ADAPTIVE wind assumed until estimated, m/s', 0.0, 60.0)
    # safety (limits.py, supervision.py): appended here, owned with the safe-reactions table of docs/controller.md
    main_current_margin_a: float = _f(3.0, 'the hard limits keep the predicted main current this far below '
                                      'main_current_peak_a (the driver trips there), A', 0.0, 20.0)
    main_current_cont_margin_a: float = _f(1.0, 'the continuous-current limit holds the rms this far below '
                                           'main_current_cont_a (the driver\'s I^2 t trips there), A', 0.0, 20.0)
    limit_speed_lead_s: float = _f(0.15, 'the current limits predict the motor speed this far ahead from the '
                                   'estimated acceleration (estimate lag + one control period), s', 0.0, 1.0)
    limit_guard_hold_s: float = _f(0.3, 'after a raw current reading past the set-point the command stays in the '
                                   'window around that reading\'s back emf this long (the estimate lags), s', 0.0, 5.0)
    limit_guard_lead_s: float = _f(0.04, 'the fast current guard predicts the raw back emf this far ahead from its '
                                   'rate (a 20 ms servo frame plus the latency), s', 0.0, 0.5)
    pitch_hold_rad: float = _f(10 * DEG, 'pitch set-point of an airborne glider in a FAULT that ramps the drives to '
                               'zero: flown as a kite on the stopped winch (a cable break keeps the retrieve pitch), '
                               'rad', -0.5, 0.6)
    cable_overrun_pitch_rad: float = _f(-5 * DEG, 'pitch set-point while the cable is past cable_hard_max_m and '
                                        'still paying out (the glider out-pulls the brake), rad', -0.5, 0.6)
    slack_brake_current_a: float = _f(15.0, 'slack tether (estimated tension below tension_margin_n) while the drum '
                                      'pays out: the drum is braked at this current (0: off), A', 0.0, 40.0)
    cable_break_time_s: float = _f(15.0, 'estimated tension below tension_margin_n this long while flying: cable '
                                   'break, FAULT (longer than any normal slack at a phase turn), s', 0.5, 120.0)
    cable_break_reset_s: float = _f(0.5, 'the cable-break clock stops only after the estimated tension has been '
                                    'above tension_margin_n this long (the estimate is noisy), s', 0.0, 10.0)
    cable_break_mean_s: float = _f(2.0, 'the cable-break test uses the estimated tension averaged over this long (the '
                                   'Kalman estimate scatters +-5 N around a 7-10 N reel-in tension), s', 0.0, 30.0)
    stall_airspeed_mps: float = _f(15.0, 'glider airspeed (telemetry) below this, with the nose stall_pitch_excess_rad '
                                   'above the set-point: a stall, m/s', 0.0, 40.0)
    stall_pitch_excess_rad: float = _f(10 * DEG, 'a stall needs the pitch this far above our set-point (the '
                                       'autopilot no longer holds it), rad', 0.0, 1.5)
    stall_debounce_s: float = _f(1.0, 'airspeed below stall_airspeed_mps this long: stall, reel in, s', 0.0, 30.0)
    stall_fault_s: float = _f(8.0, 'a stall lasting this long: FAULT holding the retrieve current, s', 0.0, 120.0)
    stall_recover_margin_mps: float = _f(2.0, 'a stall ends with the airspeed this far above stall_airspeed_mps, m/s',
                                         0.0, 20.0)

    @property
    def winch_ratio_per_m(self) -> float:
        """k = GR/CR, rad of motor per m of cable (eq 3.23)."""
        return self.gear_ratio / self.capstan_radius_m

    def problems(self) -> List[str]:
        """Reasons these settings are unusable (ranges, and the relations between fields)."""
        out = [r for r in (check(s, getattr(self, s.name)) for s in param_specs()) if r]
        if self.cable_min_m >= self.cable_max_m:
            out.append(f'cable_min_m {self.cable_min_m:g} must be below cable_max_m {self.cable_max_m:g}')
        if not self.cable_hard_min_m <= self.cable_min_m:
            out.append(f'cable_hard_min_m {self.cable_hard_min_m:g} must not exceed cable_min_m '
                       f'{self.cable_min_m:g}')
        if not self.cable_max_m <= self.cable_hard_max_m:
            out.append(f'cable_max_m {self.cable_max_m:g} must not exceed cable_hard_max_m '
                       f'{self.cable_hard_max_m:g}')
        if self.adaptive_cable_max_m > 0.0 and not (self.cable_min_m < self.adaptive_cable_max_m
                                                     <= self.cable_hard_max_m):
            out.append(f'adaptive_cable_max_m {self.adaptive_cable_max_m:g} must be above cable_min_m '
                       f'{self.cable_min_m:g} and not exceed cable_hard_max_m {self.cable_hard_max_m:g}')
        if self.main_current_cont_a > self.main_current_peak_a:
            out.append('main_current_cont_a must not exceed main_current_peak_a')
        return out

    def with_values(self, values: Mapping[str, Any]) -> 'ControllerSettings':
        """A copy with values changed; ValueError naming the key when one is unknown or bad."""
        clean = _normalise(values)
        new = replace(self, **clean)
        bad = new.problems()
        if bad:
            raise ValueError('; '.join(bad))
        return new


def param_specs() -> List[ParamSpec]:
    specs = []
    for f in fields(ControllerSettings):
        default = f.default if f.default is not MISSING else None
        md = f.metadata
        specs.append(ParamSpec(f.name, default, md.get('description', ''), md.get('min'), md.get('max')))
    return specs


# the names the scenario files use (src/kite_sim/scenarios/*.yaml) for the same settings
ALIASES = {'deploy_pitch_deg': 'pitch_deploy_deg', 'retrieve_pitch_deg': 'pitch_retrieve_deg',
           'launch_pitch_deg': 'pitch_launch_deg', 'min_cable_m': 'cable_min_m', 'max_cable_m': 'cable_max_m'}


def _normalise(values: Mapping[str, Any]) -> Dict[str, Any]:
    known = {f.name: f for f in fields(ControllerSettings)}
    out: Dict[str, Any] = {}
    for key, value in values.items():
        key = ALIASES.get(key, key)
        name = key
        if key.endswith('_deg') and key[:-4] + '_rad' in known:
            name, value = key[:-4] + '_rad', float(value) * DEG
        if name not in known:
            raise ValueError(f"unknown controller setting '{key}'; known: {', '.join(sorted(known))}")
        default = known[name].default
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        out[name] = value
    return out


def from_mapping(values: Mapping[str, Any], base: ControllerSettings = ControllerSettings()) -> ControllerSettings:
    """Settings from a scenario's `controller:` section (other keys such as `mode` are the caller's)."""
    return base.with_values(values)
