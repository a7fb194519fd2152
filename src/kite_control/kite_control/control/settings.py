"""The controller's set-points and limits: nested groups, each law reading only its own (the nested parameter
YAML of ros2_controllers). Units are in the names and every field has a range.

A group's fields are parameters named `group.field` (`cycle.deploy_current_a`, `winch.gear_ratio`); the
node declares them from param_specs(), the batch runner reads a scenario's `controller:` section (nested
mappings or dotted keys, a pitch also as `<name>_deg` in place of `<name>_rad`) through with_values().
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import Any, Dict, List, Mapping

from kite_common.params import ParamSpec, check, setting, specs_from_dataclass
from kite_model.winch_settings import WinchSettings

DEG = math.pi / 180.0


@dataclass(frozen=True)
class LaunchSettings:        # Figure 10.3
    time_s: float = setting(20.0, 'launch profile total time tTot, s (field-tunable)', 6.5, 300.0)
    pitch_rad: float = setting(10 * DEG, 'pitch set-point during launch, rad', -0.5, 0.6)
    max_cable_m: float = setting(60.0, 'LAUNCH refused with more cable paid out than this, m', 0.0, 2000.0)


@dataclass(frozen=True)
class CycleSettings:         # DEPLOY, RETRIEVE and AUTO's relay (Figures 10.8, 6.1-6.4; 10.3.2-10.3.3)
    # 15 A, not the thesis's 20: at 20 A the default winch holds the Aerosonde at its 0 V point (docs/sim.md)
    deploy_current_a: float = setting(15.0, 'reel-out main current set-point magnitude, A (main current = -this)',
                                      0.0, 40.0)
    storage_current_a: float = setting(4.0, 'storage drum current set-point magnitude, A (reel-in torque)', 0.0, 10.0)
    storage_kp_v_per_a: float = setting(0.1, 'storage current PI proportional gain, V/A', 0.0, 10.0)
    storage_ki_v_per_as: float = setting(2.0, 'storage current PI integral gain, V/(A*s)', 0.0, 100.0)
    retrieve_current_a: float = setting(5.0, 'reel-in main current set-point magnitude, A (main current = -this)',
                                        0.0, 40.0)
    retrieve_kp_v_per_a: float = setting(0.05, 'retrieve current PI proportional gain, V/A', 0.0, 10.0)
    retrieve_ki_v_per_as: float = setting(1.0, 'retrieve current PI integral gain, V/(A*s)', 0.0, 100.0)
    cable_min_m: float = setting(80.0, 'relay: switch to reel-out at this cable length, m', 1.0, 2000.0)
    cable_max_m: float = setting(160.0, 'relay: switch to reel-in at this cable length, m', 1.0, 2000.0)
    pitch_deploy_rad: float = setting(20 * DEG, 'pitch set-point while reeling out, rad', -0.5, 0.6)
    pitch_retrieve_rad: float = setting(1 * DEG, 'pitch set-point while reeling in, rad', -0.5, 0.6)


@dataclass(frozen=True)
class LimitSettings:         # limits.py: every demand, every mode
    cable_hard_min_m: float = setting(10.0, 'hard minimum cable length: no reel-in below, m', 0.0, 2000.0)
    cable_hard_max_m: float = setting(450.0, 'hard maximum cable length: no pay-out above, m', 1.0, 2000.0)
    main_current_peak_a: float = setting(29.0, 'main drive peak current, A (Table 6.3), where the driver trips; the '
                                         'limits stay main_current_margin_a below it', 1.0, 60.0)
    main_current_margin_a: float = setting(3.0, 'the hard limits keep the predicted main current this far below '
                                           'main_current_peak_a (the driver trips there), A', 0.0, 20.0)
    main_current_cont_a: float = setting(12.5, 'main drive continuous (rms, I^2 t) current limit, A', 1.0, 60.0)
    main_current_cont_margin_a: float = setting(1.0, 'the continuous-current limit holds the rms this far below '
                                                'main_current_cont_a (the driver\'s I^2 t trips there), A', 0.0, 20.0)
    thermal_time_constant_s: float = setting(900.0, 'time constant of the I^2 t (rms) current filter, s (the '
                                             'driver\'s heating model has 900 s)', 1.0, 7200.0)
    tension_margin_n: float = setting(5.0, 'tension margin above zero: below it the winch stops pulling, N',
                                      0.0, 500.0)
    # off by default: at the chain gear the capped winch reels out faster, and a neutral (0 V) drive then brakes
    # past the driver's 29 A (docs/controller.md, the tension cap)
    tension_max_n: float = setting(0.0, 'highest tension while flying, N (Table 7.5: 150): the main current is '
                                   'capped at the steady tension tension_cap_margin_n under it (0: no cap)',
                                   0.0, 2000.0)
    tension_cap_margin_n: float = setting(25.0, 'the current cap leaves this much of tension_max_n for the transients '
                                          '(the envelope trims the pitch against those), N', 0.0, 500.0)
    main_voltage_max_v: float = setting(24.0, 'main drive voltage limit (and never above the battery), V', 0.0, 48.0)
    storage_voltage_max_v: float = setting(12.0, 'storage drive voltage limit outside launch, V', 0.0, 24.0)
    storage_overdrive_v: float = setting(24.0, 'storage drive voltage limit during launch (overdrive), V', 0.0, 48.0)
    speed_lead_s: float = setting(0.15, 'the current limits predict the motor speed this far ahead from the '
                                  'estimated acceleration (estimate lag + one control period), s', 0.0, 1.0)
    guard_hold_s: float = setting(0.3, 'after a raw current reading past the set-point the command stays in the '
                                  'window around that reading\'s back emf this long (the estimate lags), s', 0.0, 5.0)
    guard_lead_s: float = setting(0.04, 'the fast current guard predicts the raw back emf this far ahead from its '
                                  'rate (a 20 ms servo frame plus the latency), s', 0.0, 0.5)
    slack_brake_current_a: float = setting(15.0, 'slack tether (estimated tension below tension_margin_n) while the '
                                           'drum pays out: the drum is braked at this current (0: off), A', 0.0, 40.0)
    cable_overrun_pitch_rad: float = setting(-5 * DEG, 'pitch set-point while the cable is past cable_hard_max_m and '
                                             'still paying out (the glider out-pulls the brake), rad', -0.5, 0.6)


@dataclass(frozen=True)
class ReactionSettings:      # the safe reactions (reactions.py, supervision.py)
    estimate_timeout_s: float = setting(0.5, '/winch/state older than this is stale: FAULT, s', 0.02, 10.0)
    invalid_timeout_s: float = setting(2.0, '/winch/state flagged not valid for longer than this: FAULT, s',
                                       0.0, 60.0)
    glider_timeout_s: float = setting(3.0, '/glider/state older than this counts as a lost link, s', 0.1, 60.0)
    ground_altitude_m: float = setting(2.0, 'glider below this height above the winch is on the ground, m',
                                       0.0, 100.0)
    require_autopilot: bool = setting(True, 'refuse flying modes without a live autopilot link (false: field day 1, '
                                      'no autopilot)')
    pitch_hold_rad: float = setting(10 * DEG, 'pitch set-point of an airborne glider in a FAULT that ramps the drives '
                                    'to zero: flown as a kite on the stopped winch (a cable break keeps the retrieve '
                                    'pitch), rad', -0.5, 0.6)
    cable_break_time_s: float = setting(15.0, 'estimated tension below limits.tension_margin_n this long while '
                                        'flying: cable break, FAULT (longer than any normal slack at a phase turn), s',
                                        0.5, 120.0)
    cable_break_reset_s: float = setting(0.5, 'the cable-break clock stops only after the estimated tension has been '
                                         'above the margin this long (the estimate is noisy), s', 0.0, 10.0)
    cable_break_mean_s: float = setting(2.0, 'the cable-break test uses the estimated tension averaged over this long '
                                        '(the Kalman estimate scatters +-5 N around a 7-10 N reel-in tension), s',
                                        0.0, 30.0)


@dataclass(frozen=True)
class StallSettings:         # supervision.py
    airspeed_mps: float = setting(15.0, 'glider airspeed (telemetry) below this, with the nose pitch_excess_rad above '
                                  'the set-point: a stall, m/s', 0.0, 40.0)
    pitch_excess_rad: float = setting(10 * DEG, 'a stall needs the pitch this far above our set-point (the '
                                      'autopilot no longer holds it), rad', 0.0, 1.5)
    debounce_s: float = setting(1.0, 'airspeed below airspeed_mps this long: stall, reel in, s', 0.0, 30.0)
    fault_s: float = setting(8.0, 'a stall lasting this long: FAULT holding the retrieve current, s', 0.0, 120.0)
    recover_margin_mps: float = setting(2.0, 'a stall ends with the airspeed this far above airspeed_mps, m/s',
                                        0.0, 20.0)


@dataclass(frozen=True)
class AdaptiveSettings:      # adaptive.py
    tension_per_speed2: float = setting(9.0, 'reel-out law T = c*v^2: c, N*s^2/m^2', 0.1, 100.0)
    min_current_a: float = setting(2.0, 'lowest main current magnitude, A', 0.0, 40.0)
    reel_out_airspeed_mps: float = setting(18.0, 'the reel-out brakes harder while the airspeed is below this '
                                           '(stall at 15 m/s), m/s', 0.0, 60.0)
    reel_out_airspeed_gain_a_per_mps: float = setting(4.0, 'reel-out current added per m/s of airspeed below '
                                                      'reel_out_airspeed_mps, A/(m/s)', 0.0, 100.0)
    reel_in_speed_mps: float = setting(4.1, 'reel-in speed target, m/s', 0.1, 20.0)
    reel_in_angle_full_rad: float = setting(0.3, 'the reel-in runs at full speed while the tether is at least this far '
                                            'from the vertical, rad', 0.0, 1.5)
    reel_in_angle_stop_rad: float = setting(0.12, 'and stops when it is this close to the vertical (over the winch), '
                                            'rad', 0.0, 1.5)
    reel_in_current_max_a: float = setting(10.0, 'highest reel-in current, A', 0.0, 40.0)
    speed_kp_a_per_mps: float = setting(3.0, 'reel-in speed loop gain, A per m/s', 0.0, 100.0)
    speed_ki_a_per_m: float = setting(3.0, 'reel-in speed loop integral gain, A per m', 0.0, 100.0)
    pitch_deploy_rad: float = setting(27 * DEG, 'reel-out pitch at 22 m/s, rad (alpha stays below the aero model\'s '
                                      '17 deg)', -0.5, 0.6)
    pitch_deploy_slope_rad_per_mps: float = setting(0.0, 'reel-out pitch change per m/s of wind', -0.2, 0.2)
    pitch_retrieve_rad: float = setting(2 * DEG, 'first reel-in pitch (then trimmed), and the highest during the '
                                        'reel-in brake, rad', -0.5, 0.6)
    pitch_trim_rad_per_n_s: float = setting(0.003, 'reel-in pitch trim per N of tension error per second, '
                                            'rad/(N*s)', 0.0, 0.1)
    pitch_trim_kp_rad_per_n: float = setting(0.03, 'reel-in pitch raised by this per N the tension is below its '
                                             'target (the trim\'s proportional part, slack side only), rad/N',
                                             0.0, 0.2)
    retrieve_tension_n: float = setting(12.0, 'reel-in tension target of the pitch trim, N', 0.0, 500.0)
    turn_tension_n: float = setting(12.0, 'reel-in -> reel-out turn: the pull kept while the drum still reels in '
                                   '(above Table 7.5\'s 5 N; 0: no torque, the tension floor\'s pull only), N',
                                   0.0, 100.0)
    tension_max_n: float = setting(150.0, 'ADAPTIVE flies inside this tension (Table 7.5: 150 N): the reel-out '
                                   'governor (envelope) and the tension cap (limits) act in ADAPTIVE at this bound '
                                   'whatever envelope.enabled and limits.tension_max_n say (0: as in the other '
                                   'modes)', 0.0, 2000.0)
    retrieve_tension_share: float = setting(0.6, 'the reel-in tension target at most this share of the pull the '
                                            'highest reel-in current makes (k K_t reel_in_current_max_a; above '
                                            'it the drum stands still)', 0.05, 1.0)
    retrieve_margin_sigmas: float = setting(1.5, 'the reel-in target is raised by this many standard deviations of '
                                            'the reel-in tension (turbulence: a swing below 0 is slack)', 0.0, 10.0)
    pitch_rate_rad_per_s: float = setting(0.1, 'pitch set-point slew rate limit, rad/s (a step from 20 deg down '
                                          'drops the tether slack)', 0.01, 10.0)
    brake_speed_mps: float = setting(-0.5, 'the reel-in starts at the peak current (through zero speed) until the '
                                     'cable speed is below this, m/s (+ pay-out)', -5.0, 10.0)
    speed_lead_s: float = setting(0.0, 'speed estimate extrapolated by its acceleration this far ahead (the '
                                  'estimator delay), s', 0.0, 1.0)
    min_airspeed_mps: float = setting(19.0, 'below this airspeed the pitch set-point is lowered (stall at 15 m/s), '
                                      'm/s', 0.0, 60.0)
    airspeed_gain_rad_per_mps: float = setting(0.05, 'pitch reduction per m/s below min_airspeed_mps, rad/(m/s)',
                                               0.0, 1.0)
    pitch_min_rad: float = setting(-6 * DEG, 'lowest pitch set-point, rad', -0.5, 0.6)
    min_altitude_m: float = setting(25.0, 'below this height the reel-in pitch is raised, m', 0.0, 500.0)
    cable_max_m: float = setting(250.0, 'relay: reel-in once the cable reaches this (in place of cycle.cable_max_m; '
                                 '0: cycle.cable_max_m), m', 0.0, 2000.0)
    wind_default_mps: float = setting(22.0, 'wind assumed until estimated, m/s', 0.0, 60.0)


@dataclass(frozen=True)
class SpoilerSettings:       # spoiler.py, thesis 5.3 (ADAPTIVE's reel-in)
    fraction: float = setting(0.35, 'reel-in spoiler at the reference tether angle, 0-1 (0: no spoiler, e.g. a glider '
                              'without one)', 0.0, 1.0)
    gain_per_rad: float = setting(3.0, 'spoiler added per rad of tether angle below angle_ref_rad, 1/rad', 0.0, 50.0)
    angle_ref_rad: float = setting(0.35, 'reference tether angle from the vertical, rad', 0.0, 1.5)
    airspeed_min_mps: float = setting(17.0, 'no spoiler at or below this airspeed (its lift is needed), m/s',
                                      0.0, 60.0)
    per_mps: float = setting(0.15, 'spoiler allowed per m/s of airspeed above airspeed_min_mps, 1/(m/s)', 0.0, 10.0)
    rate_per_s: float = setting(0.2, 'spoiler slew rate, fraction per s', 0.01, 10.0)


@dataclass(frozen=True)
class EnvelopeSettings:      # envelope.py: the reel-out governor, AUTO's and ADAPTIVE's alike
    enabled: bool = setting(False, 'trim the reel-out pitch down while the drive cannot brake the reel-out or the '
                            'tension is high (false: the laws alone)')
    tension_high_n: float = setting(145.0, 'above this estimated reel-out tension the pitch trim comes down, N '
                                    '(Table 7.5: 150; gear 2 holds ~133 N at its 26 A set-point)', 10.0, 2000.0)
    tension_margin_sigmas: float = setting(1.0, 'the tension bound comes down by this many standard deviations of the '
                                           'reel-out tension (its swings in turbulence)', 0.0, 10.0)
    voltage_fraction: float = setting(0.95, 'and above this fraction of the fastest reel-out the drive brakes at its '
                                      'current (eq 3.25)', 0.1, 1.0)
    excess_full: float = setting(0.2, 'an excess of this fraction of its bound trims at the full rate', 0.01, 10.0)
    trim_down_rad_per_s: float = setting(0.5, 'fastest pitch-down trim rate, rad/s', 0.0, 5.0)
    trim_recover_rad_per_s: float = setting(0.02, 'trim recovery rate while the ceiling holds the pitch and both are '
                                            'inside their bounds (in proportion to the margin), rad/s',
                                            0.0, 5.0)
    trim_min_rad: float = setting(-20 * DEG, 'the largest pitch-down trim, rad', -1.0, 0.0)
    pitch_min_rad: float = setting(-6 * DEG, 'lowest trimmed pitch set-point, rad', -0.5, 0.6)


@dataclass(frozen=True)
class OverheadSettings:      # overhead.py: AUTO's over-the-winch guard
    enabled: bool = setting(True, 'AUTO ends a reel-in that has carried the glider past the winch (false: the '
                            'thesis\'s relay alone)')
    cross_angle_rad: float = setting(0.1, 'a reel-in has brought the glider over the winch once the tether is this '
                                     'close to the vertical (acos(h / L)), rad', 0.0, 1.5)
    upwind_angle_rad: float = setting(0.25, 'past the winch, the reel-in ends with the tether this far from the '
                                      'vertical (Table 6.4\'s reel-ins end up to 0.18 rad upwind), rad', 0.0, 1.5)
    min_cable_m: float = setting(20.0, 'not with less cable out than this (the geometry is noise near the winch), m',
                                 0.0, 2000.0)
    debounce_s: float = setting(0.5, 'the pass near the vertical must hold this long (there height noise reads as '
                                'angle), s', 0.0, 10.0)


@dataclass(frozen=True)
class ControllerSettings:
    control_rate_hz: float = setting(50.0, 'rate of /winch/command, Hz', 1.0, 500.0)
    winch: WinchSettings = field(default_factory=WinchSettings)
    launch: LaunchSettings = field(default_factory=LaunchSettings)
    cycle: CycleSettings = field(default_factory=CycleSettings)
    limits: LimitSettings = field(default_factory=LimitSettings)
    reactions: ReactionSettings = field(default_factory=ReactionSettings)
    stall: StallSettings = field(default_factory=StallSettings)
    adaptive: AdaptiveSettings = field(default_factory=AdaptiveSettings)
    spoiler: SpoilerSettings = field(default_factory=SpoilerSettings)
    envelope: EnvelopeSettings = field(default_factory=EnvelopeSettings)
    overhead: OverheadSettings = field(default_factory=OverheadSettings)

    @property
    def winch_ratio_per_m(self) -> float:
        """k = GR/CR, rad of motor per m of cable (eq 3.23)."""
        return self.winch.winch_ratio_per_m

    def problems(self) -> List[str]:
        """Reasons these settings are unusable (ranges, and the relations between fields)."""
        flat = flatten(self)
        out = [r for r in (check(s, flat[s.name]) for s in param_specs()) if r]
        c, lim, a = self.cycle, self.limits, self.adaptive
        if c.cable_min_m >= c.cable_max_m:
            out.append(f'cycle.cable_min_m {c.cable_min_m:g} must be below cycle.cable_max_m {c.cable_max_m:g}')
        if not lim.cable_hard_min_m <= c.cable_min_m:
            out.append(f'limits.cable_hard_min_m {lim.cable_hard_min_m:g} must not exceed cycle.cable_min_m '
                       f'{c.cable_min_m:g}')
        if not c.cable_max_m <= lim.cable_hard_max_m:
            out.append(f'cycle.cable_max_m {c.cable_max_m:g} must not exceed limits.cable_hard_max_m '
                       f'{lim.cable_hard_max_m:g}')
        if a.cable_max_m > 0.0 and not c.cable_min_m < a.cable_max_m <= lim.cable_hard_max_m:
            out.append(f'adaptive.cable_max_m {a.cable_max_m:g} must be above cycle.cable_min_m {c.cable_min_m:g} '
                       f'and not exceed limits.cable_hard_max_m {lim.cable_hard_max_m:g}')
        if lim.main_current_cont_a > lim.main_current_peak_a:
            out.append('limits.main_current_cont_a must not exceed limits.main_current_peak_a')
        return out

    def with_values(self, values: Mapping[str, Any]) -> 'ControllerSettings':
        """A copy with values changed (dotted names or nested mappings); ValueError naming the key when one is
        unknown or bad."""
        groups: Dict[str, Dict[str, Any]] = {}
        top: Dict[str, Any] = {}
        for name, value in _normalise(values).items():
            group, _, key = name.rpartition('.')
            (groups.setdefault(group, {}) if group else top)[key] = value
        new = replace(self, **top, **{g: replace(getattr(self, g), **kv) for g, kv in groups.items()})
        bad = new.problems()
        if bad:
            raise ValueError('; '.join(bad))
        return new


def param_specs() -> List[ParamSpec]:
    return specs_from_dataclass(ControllerSettings)


def flatten(settings: ControllerSettings) -> Dict[str, Any]:
    """{'cycle.deploy_current_a': 15.0, ...}: every parameter's value, by its name."""
    out = {}
    for f in fields(settings):
        v = getattr(settings, f.name)
        if is_dataclass(v):
            out.update({f'{f.name}.{g.name}': getattr(v, g.name) for g in fields(v)})
        else:
            out[f.name] = v
    return out


def _dotted(values: Mapping[str, Any], prefix: str = '') -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for k, v in values.items():
        if isinstance(v, Mapping):
            out.update(_dotted(v, f'{prefix}{k}.'))
        else:
            out[f'{prefix}{k}'] = v
    return out


def _normalise(values: Mapping[str, Any]) -> Dict[str, Any]:
    known = {s.name: s for s in param_specs()}
    out: Dict[str, Any] = {}
    for key, value in _dotted(values).items():
        name = key
        if key.endswith('_deg') and key[:-4] + '_rad' in known:
            name, value = key[:-4] + '_rad', float(value) * DEG
        if name not in known:
            near = [n for n in known if n.endswith('.' + key) or n.endswith('.' + key.replace('_deg', '_rad'))]
            hint = f"did you mean {' or '.join(near)}?" if near else f"known: {', '.join(sorted(known))}"
            raise ValueError(f"unknown controller setting '{key}'; {hint}")
        if isinstance(known[name].default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        out[name] = value
    return out


def from_mapping(values: Mapping[str, Any], base: ControllerSettings = ControllerSettings()) -> ControllerSettings:
    """Settings from a scenario's `controller:` section (other keys such as `mode` are the caller's)."""
    return base.with_values(values)
