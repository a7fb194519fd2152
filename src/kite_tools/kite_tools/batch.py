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
from dataclasses import dataclass, field, replace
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
from kite_model.winch_settings import WinchSettings
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario

TELEMETRY_PERIOD_S = 0.2          # MP2028 telemetry at 5 Hz (thesis Table 8.4)
TENSION_MIN_N, TENSION_MAX_N = 5.0, 150.0   # thesis Table 7.5, the prototype's practical limits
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
    base = replace(ControllerSettings(), winch=WinchSettings.from_params(scenario.winch_params()))
    section = dict(scenario.controller if section is None else section)
    return base.with_values({k: v for k, v in section.items() if k not in BATCH_KEYS})


def _estimator(scenario):
    spec = scenario.estimator or 'lag'
    kind, settings = (spec, {}) if isinstance(spec, str) else (spec.get('kind', 'lag'),
                                                               {k: v for k, v in spec.items() if k != 'kind'})
    return kind, make_estimator(kind, scenario.winch_params(), **settings)


TRACE_KEYS = ('t', 'speed', 'est_speed', 'tension', 'est_tension', 'length', 'mode', 'phase', 'main_v', 'main_i',
              'pitch', 'alpha', 'height', 'events', 'airspeed', 'theta', 'pitch_sp', 'elevator')


class _Figures:
    """The truth's own accounting over a run (main drive, as Table 6.4: the thesis's Chapter 6 model has no
    drum), and the trace."""

    def __init__(self):
        self.cycles = CycleAccounting(keep=100000)
        self.min_tension, self.cable_min, self.cable_max = math.inf, math.inf, -math.inf
        self.events_seen, self.slack_s, self.aero_out_s, self.max_alpha = 0, 0.0, 0.0, -math.inf
        self.i2_s, self.cycling_s = 0.0, 0.0    # main current squared over the cycling time: the rms the motor sees
        self.stall_s, self.peak_current_a, self.max_tension = 0.0, 0.0, -math.inf
        self.tension_low_s = self.tension_high_s = 0.0
        self.rec = {k: [] for k in TRACE_KEYS}

    def add(self, t: float, dt: float, truth, pm: P.PhaseMachine) -> None:
        self.events_seen |= truth.events
        if truth.events & EVENT_SLACK:
            self.slack_s += dt
        if truth.events & EVENT_STALL:
            self.stall_s += dt
        airborne = not truth.on_ground and truth.launched
        cycling = pm.mode in P.CYCLING_MODES
        self.cycles.update(t, dt, pm.phase if cycling else 0, truth.tension_n * truth.cable_speed_mps,
                           -truth.main_voltage_v * truth.main_current_a, truth.cable_length_m)
        if cycling and airborne:
            if not truth.aero_in_range:
                self.aero_out_s += dt
            self.max_alpha = max(self.max_alpha, truth.alpha_rad)
            self.i2_s += truth.main_current_a ** 2 * dt
            self.cycling_s += dt
            self.min_tension = min(self.min_tension, truth.tension_n)
            self.max_tension = max(self.max_tension, truth.tension_n)
            self.tension_low_s += dt if truth.tension_n < TENSION_MIN_N else 0.0
            self.tension_high_s += dt if truth.tension_n > TENSION_MAX_N else 0.0
            self.peak_current_a = max(self.peak_current_a, abs(truth.main_current_a))
            self.cable_min = min(self.cable_min, truth.cable_length_m)
            self.cable_max = max(self.cable_max, truth.cable_length_m)

    def record(self, t: float, truth, state, pm: P.PhaseMachine, pitch_sp: float) -> None:
        for k, v in zip(TRACE_KEYS, (t, truth.cable_speed_mps, state.cable_speed_mps, truth.tension_n,
                                     state.tension_n, truth.cable_length_m, pm.mode, pm.phase, truth.main_voltage_v,
                                     truth.main_current_a, truth.pitch_rad, truth.alpha_rad, truth.height_m,
                                     truth.events, truth.airspeed_mps, truth.theta_rad, pitch_sp,
                                     truth.surfaces_rad[0]), strict=True):
            self.rec[k].append(v)

    def summary(self) -> Dict[str, object]:
        return {
            'min_tension_n': fin(self.min_tension), 'max_tension_n': fin(self.max_tension),
            'tension_below_5n_s': self.tension_low_s, 'tension_above_150n_s': self.tension_high_s,
            'stall_time_s': self.stall_s, 'peak_main_current_a': self.peak_current_a,
            'crashed': bool(self.events_seen & EVENT_CRASH), 'stalled': bool(self.events_seen & EVENT_STALL),
            'slack': bool(self.events_seen & EVENT_SLACK), 'slack_time_s': self.slack_s,
            'aero_out_of_range_s': self.aero_out_s,
            'main_current_rms_a': math.sqrt(self.i2_s / self.cycling_s) if self.cycling_s > 0 else None,
            'max_alpha_deg': math.degrees(self.max_alpha) if math.isfinite(self.max_alpha) else None,
            'cable_min_m': fin(self.cable_min), 'cable_max_m': fin(self.cable_max),
        }


def fin(v: float) -> Optional[float]:
    return v if math.isfinite(v) else None


class _Loop:
    """One control period of the graph, in one process: plant, Phidgets, driver conversions, estimator,
    autopilot telemetry, PhaseMachine, Sabertooth."""

    def __init__(self, sc, settings: ControllerSettings, est, mode_name: str):
        self.sc, self.est, self.mode = sc, est, MODES[mode_name]
        self.plant, self.pm = Plant(sc), P.PhaseMachine(settings)
        self.dt = 1.0 / settings.control_rate_hz
        self.last_count: Optional[int] = None
        self.last_event_t = self.plant.t
        self.glider: Optional[GliderInfo] = None
        self.next_telemetry = self.plant.t
        self.state = None
        self.requested = False
        self.main_pulse = self.storage_pulse = 1500.0

    def sense(self):
        """The plant advances; its readings reach the estimator as the driver would give them."""
        plant = self.plant
        plant.step(self.dt)
        t, truth, a = plant.t, plant.truth(), plant.analog()
        i_main = current_from_1122_ratio(a.main_current_ratio)
        i_storage = current_from_1122_ratio(a.storage_current_ratio)
        v_bat = voltage_from_1135(a.battery_sensor_v)
        v_main, v_storage = voltage_from_pulse(self.main_pulse, v_bat), voltage_from_pulse(self.storage_pulse, v_bat)
        samples = [(e.position, e.event_time_s) for e in plant.encoder_events()]
        if not samples and self.last_count is not None:      # the driver's 10 Hz keep-alive of a silent encoder
            samples = [(self.last_count, self.last_event_t)]
        for count, ev_t in samples:
            self.state = self.est.update(SensorSample(
                t_s=t, encoder_count=count, encoder_event_time_s=ev_t, main_current_a=i_main,
                storage_current_a=i_storage, battery_voltage_v=v_bat, main_applied_voltage_v=v_main,
                storage_applied_voltage_v=v_storage))
            self.last_count, self.last_event_t = count, ev_t
        if t >= self.next_telemetry - 1e-9:
            self.glider = GliderInfo(t_s=t, link_ok=not (truth.active_faults & SIM_FAULT_LINK_LOSS),
                                     relative_altitude_m=truth.height_m, airspeed_mps=truth.airspeed_mps,
                                     pitch_rad=truth.pitch_rad)
            self.next_telemetry += TELEMETRY_PERIOD_S
        return t, truth, v_bat

    def act(self, t: float, v_bat: float):
        """The mode is asked for once the estimate is valid (LAUNCH first from the ground); the demand drives
        the Sabertooth through Figure 10.17's corrected pulse."""
        pm, ctx = self.pm, P.Context(t, self.state, self.glider, 0)
        if not self.requested and self.state is not None and self.state.valid:
            ok, reason = pm.request_mode(self.mode, ctx)
            if not ok and 'on the ground' in reason:
                ok, reason = pm.request_mode(P.MODE_LAUNCH, ctx, after_launch=self.mode)
            self.requested = ok or self.mode == P.MODE_STOP
        d = pm.update(t, self.state, self.glider, 0)
        battery = v_bat if v_bat > 1.0 else 24.0
        self.main_pulse, _ = pulse_from_voltage(d.main_voltage_v, battery)
        self.storage_pulse, _ = pulse_from_voltage(d.storage_voltage_v, battery)
        self.plant.set_pulses(self.main_pulse, self.storage_pulse)
        if self.requested:          # until the controller takes over, the autopilot holds the scenario's pitch
            self.plant.set_pitch_setpoint(d.pitch_setpoint_rad)
            self.plant.set_spoiler(d.spoiler)
        return d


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
    loop, fig = _Loop(sc, settings, est, mode_name), _Figures()
    tracing = keep_trace or sc.estimator is not None      # the trace feeds the estimation errors, if asked for
    t_end = loop.plant.t + duration
    wall0 = time.perf_counter()
    while loop.plant.t < t_end - 1e-9:
        t, truth, v_bat = loop.sense()
        d = loop.act(t, v_bat)
        fig.add(t, loop.dt, truth, loop.pm)
        if tracing and loop.state is not None:
            fig.record(t, truth, loop.state, loop.pm, d.pitch_setpoint_rad)
    wall = time.perf_counter() - wall0
    return BatchResult(_summary(sc, loop, fig, kind, duration, skip_cycles, wall), list(fig.cycles.cycles),
                       fig.rec if keep_trace else {})


def _summary(sc, loop: _Loop, fig: _Figures, kind: str, duration: float, skip_cycles: int,
             wall: float) -> Dict[str, object]:
    cycles, pm, rec = list(fig.cycles.cycles), loop.pm, fig.rec
    summary: Dict[str, object] = {'scenario': sc.name, 'mode': str(sc.controller.get('mode', 'auto')),
                                  'duration_s': duration, 'skipped_cycles': min(skip_cycles, len(cycles))}
    summary.update(summarise(cycles, skip_cycles))
    summary.update(fig.summary())
    summary.update({
        'realtime_factor': duration / wall if wall > 0 else None,
        'final_mode': P.MODE_NAMES[pm.mode], 'last_transition_reason': pm.reason,
        'estimator': kind, 'wind_mps': float(sc.raw['wind']['speed_mps']),
        'gear_ratio': pm.settings.winch.gear_ratio,
    })
    for key in ('thesis_mech_w', 'thesis_elec_w'):
        if key in sc.controller:
            summary[key] = sc.controller[key]
    if sc.estimator is not None and len(rec['t']) > 10:
        from kite_control.estimation.metrics import estimation_errors
        summary.update(estimation_errors(rec['t'], rec['speed'], rec['est_speed'], rec['tension'],
                                         rec['est_tension']))
    return summary
