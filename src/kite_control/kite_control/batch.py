"""The headless batch run: plant, sensor models, driver conversions, estimator and controller in one
process, no DDS, deterministic for the scenario's seeds (wind.seed, sensors.seed).

The loop mirrors the graph: every control period the plant advances, its encoder events (and, when
the encoder is silent, a repeat of the last count, as the driver's 10 Hz keep-alive does) become
SensorSamples through the driver's conversions, the estimator updates, the autopilot telemetry is
sampled at 5 Hz, the PhaseMachine computes the demand and the driver's voltage-to-pulse conversion
(Figure 10.17, with the measured battery voltage) drives the Sabertooth model.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

from kite_control.control import phases as P
from kite_control.control.cycles import CycleAccounting, CycleStats, summarise
from kite_control.control.glider import GliderInfo
from kite_control.control.settings import ControllerSettings
from kite_control.estimation import make_estimator
from kite_control.estimation.base import SensorSample
from kite_model.contract import EVENT_CRASH, EVENT_SLACK, EVENT_STALL, SIM_FAULT_LINK_LOSS
from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_model.rc_pulse import pulse_from_voltage, voltage_from_pulse
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario

TELEMETRY_PERIOD_S = 0.2          # MP2028 telemetry at 5 Hz (thesis Table 8.4)
# scenario controller-section keys that are not settings: the cycle to run and the thesis's figures
BATCH_KEYS = ('mode', 'thesis_mech_w', 'thesis_elec_w', 'thesis_efficiency')
MODES = {'auto': P.MODE_AUTO, 'adaptive': P.MODE_ADAPTIVE, 'stop': P.MODE_STOP, 'deploy': P.MODE_DEPLOY,
         'retrieve': P.MODE_RETRIEVE}


@dataclass
class BatchResult:
    summary: Dict[str, object]
    cycles: List[CycleStats] = field(default_factory=list)
    trace: Dict[str, List[float]] = field(default_factory=dict)


def controller_settings(scenario, section: Optional[dict] = None) -> ControllerSettings:
    """The scenario's `controller:` section on top of the winch model the scenario describes."""
    wp = scenario.winch_params()
    base = ControllerSettings().with_values({
        'gear_ratio': wp.gear_ratio, 'capstan_radius_m': wp.capstan_radius_m,
        'motor_resistance_ohm': wp.main.resistance_ohm, 'motor_k_e_vs_per_rad': wp.main.k_e_vs_per_rad,
        'motor_k_t_nm_per_a': wp.main.k_t_nm_per_a})
    section = dict(scenario.controller if section is None else section)
    return base.with_values({k: v for k, v in section.items() if k not in BATCH_KEYS})


def _estimator(scenario):
    spec = scenario.estimator or 'lag'
    kind, settings = (spec, {}) if isinstance(spec, str) else (spec.get('kind', 'lag'),
                                                               {k: v for k, v in spec.items() if k != 'kind'})
    return kind, make_estimator(kind, scenario.winch_params(), **settings)


def run(scenario_name: str, duration_s: Optional[float] = None, overrides: Sequence[str] = (),
        skip_cycles: int = 1, keep_trace: bool = False) -> BatchResult:
    """Run a scenario headless; the summary holds the figures `kite sim --json` writes."""
    sc = load_scenario(scenario_name, list(overrides))
    mode_name = str(sc.controller.get('mode', 'auto'))
    if mode_name not in MODES:
        raise ValueError(f"controller.mode {mode_name!r} is not one of {', '.join(MODES)}")
    settings = controller_settings(sc)
    kind, est = _estimator(sc)
    duration = sc.duration_s if duration_s is None else float(duration_s)
    if not duration > 0:
        raise ValueError(f'duration {duration!r} s must be positive')
    plant = Plant(sc)
    pm = P.PhaseMachine(settings)
    truth_cycles = CycleAccounting(keep=100000)
    dt = 1.0 / settings.control_rate_hz

    rec = {k: [] for k in ('t', 'speed', 'est_speed', 'tension', 'est_tension', 'length', 'mode', 'phase',
                           'main_v', 'main_i', 'pitch', 'alpha', 'height', 'events', 'airspeed', 'theta',
                           'pitch_sp', 'elevator')}
    min_tension, cable_min, cable_max = math.inf, math.inf, -math.inf
    events_seen = 0
    slack_s = 0.0
    aero_out_s, max_alpha = 0.0, -math.inf
    i2_s, cycling_s = 0.0, 0.0          # main current squared over the cycling time: the rms the motor sees
    last_count: Optional[int] = None
    last_event_t = plant.t
    glider: Optional[GliderInfo] = None
    next_telemetry = plant.t
    state = None
    requested = False
    t_end = plant.t + duration
    wall0 = time.perf_counter()
    main_pulse = storage_pulse = 1500.0
    while plant.t < t_end - 1e-9:
        plant.step(dt)
        t = plant.t
        truth = plant.truth()
        a = plant.analog()
        i_main = current_from_1122_ratio(a.main_current_ratio)
        i_storage = current_from_1122_ratio(a.storage_current_ratio)
        v_bat = voltage_from_1135(a.battery_sensor_v)
        v_main, v_storage = voltage_from_pulse(main_pulse, v_bat), voltage_from_pulse(storage_pulse, v_bat)
        evs = plant.encoder_events()
        samples = [(e.position, e.event_time_s) for e in evs]
        if not samples and last_count is not None:
            samples = [(last_count, last_event_t)]
        for count, ev_t in samples:
            state = est.update(SensorSample(t_s=t, encoder_count=count, encoder_event_time_s=ev_t,
                                            main_current_a=i_main, storage_current_a=i_storage,
                                            battery_voltage_v=v_bat, main_applied_voltage_v=v_main,
                                            storage_applied_voltage_v=v_storage))
            last_count, last_event_t = count, ev_t
        if t >= next_telemetry - 1e-9:
            link = not (truth.active_faults & SIM_FAULT_LINK_LOSS)
            glider = GliderInfo(t_s=t, link_ok=link, relative_altitude_m=truth.height_m,
                                airspeed_mps=truth.airspeed_mps, pitch_rad=truth.pitch_rad)
            next_telemetry += TELEMETRY_PERIOD_S
        if not requested and state is not None and state.valid:
            mode = MODES[mode_name]
            ok, reason = pm.request_mode(mode, P.Context(t, state, glider, 0))
            if not ok and 'on the ground' in reason:
                ok, reason = pm.request_mode(P.MODE_LAUNCH, P.Context(t, state, glider, 0), after_launch=mode)
            requested = ok or mode == P.MODE_STOP
        d = pm.update(t, state, glider, 0)
        main_pulse, _ = pulse_from_voltage(d.main_voltage_v, v_bat if v_bat > 1.0 else 24.0)
        storage_pulse, _ = pulse_from_voltage(d.storage_voltage_v, v_bat if v_bat > 1.0 else 24.0)
        plant.set_pulses(main_pulse, storage_pulse)
        if requested:          # until the controller takes over, the autopilot holds the scenario's pitch
            plant.set_pitch_setpoint(d.pitch_setpoint_rad)
            plant.set_spoiler(d.spoiler)

        # the truth's own accounting (main drive, as Table 6.4: the thesis's Chapter 6 model has no drum)
        events_seen |= truth.events
        if truth.events & EVENT_SLACK:
            slack_s += dt
        airborne = not truth.on_ground and truth.launched
        cycling = pm.mode in P.CYCLING_MODES
        truth_cycles.update(t, dt, pm.phase if cycling else 0, truth.tension_n * truth.cable_speed_mps,
                            -truth.main_voltage_v * truth.main_current_a, truth.cable_length_m)
        if cycling and airborne:
            if not truth.aero_in_range:
                aero_out_s += dt
            max_alpha = max(max_alpha, truth.alpha_rad)
            i2_s += truth.main_current_a ** 2 * dt
            cycling_s += dt
            min_tension = min(min_tension, truth.tension_n)
            cable_min = min(cable_min, truth.cable_length_m)
            cable_max = max(cable_max, truth.cable_length_m)
        if state is not None:
            for k, v in (('t', t), ('speed', truth.cable_speed_mps), ('est_speed', state.cable_speed_mps),
                         ('tension', truth.tension_n), ('est_tension', state.tension_n),
                         ('length', truth.cable_length_m), ('mode', pm.mode), ('phase', pm.phase),
                         ('main_v', truth.main_voltage_v), ('main_i', truth.main_current_a),
                         ('pitch', truth.pitch_rad), ('alpha', truth.alpha_rad),
                         ('height', truth.height_m), ('events', truth.events),
                         ('airspeed', truth.airspeed_mps), ('theta', truth.theta_rad),
                         ('pitch_sp', d.pitch_setpoint_rad), ('elevator', truth.surfaces_rad[0])):
                rec[k].append(v)
    wall = time.perf_counter() - wall0

    cycles = list(truth_cycles.cycles)
    summary: Dict[str, object] = {'scenario': sc.name, 'mode': mode_name, 'duration_s': duration,
                                  'skipped_cycles': min(skip_cycles, len(cycles))}
    summary.update(summarise(cycles, skip_cycles))
    summary.update({
        'min_tension_n': min_tension if math.isfinite(min_tension) else None,
        'crashed': bool(events_seen & EVENT_CRASH), 'stalled': bool(events_seen & EVENT_STALL),
        'slack': bool(events_seen & EVENT_SLACK), 'slack_time_s': slack_s,
        'aero_out_of_range_s': aero_out_s,
        'main_current_rms_a': math.sqrt(i2_s / cycling_s) if cycling_s > 0 else None,
        'max_alpha_deg': math.degrees(max_alpha) if math.isfinite(max_alpha) else None,
        'cable_min_m': cable_min if math.isfinite(cable_min) else None,
        'cable_max_m': cable_max if math.isfinite(cable_max) else None,
        'realtime_factor': duration / wall if wall > 0 else None,
        'final_mode': P.MODE_NAMES[pm.mode], 'last_transition_reason': pm.reason,
        'estimator': kind, 'wind_mps': float(sc.raw['wind']['speed_mps']),
        'gear_ratio': settings.gear_ratio,
    })
    for key in ('thesis_mech_w', 'thesis_elec_w'):
        if key in sc.controller:
            summary[key] = sc.controller[key]
    if sc.estimator is not None and len(rec['t']) > 10:
        from kite_control.estimation.metrics import estimation_errors
        summary.update(estimation_errors(rec['t'], rec['speed'], rec['est_speed'], rec['tension'],
                                         rec['est_tension']))
    return BatchResult(summary, cycles, rec if keep_trace else {})
