"""The phase machine: STOP, LAUNCH, DEPLOY, RETRIEVE, AUTO, ADAPTIVE, FAULT (thesis 10.1-10.3, Ch. 6).

update() is called at the control rate with the latest estimate, glider telemetry and driver fault
bits, and returns the Demand on the two drives and the pitch set-point. Every mode's clock (and
the phase clock within AUTO/ADAPTIVE) restarts on entry, and every PI integrator is reset on
every mode or phase change (thesis 10.3.3). The safe reactions (docs/controller.md):
stale estimate -> FAULT, drives ramped to zero (Figure 10.12); driver fault -> FAULT, ramped to
zero; autopilot link lost while flying -> FAULT holding the retrieve current (a low, steady
tension: never slack, never generating) at the retrieve pitch. FAULT is left only by STOP.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Tuple

from kite_control.control import limits as L
from kite_control.control.adaptive import AdaptivePolicy
from kite_control.control.cycles import CycleAccounting
from kite_control.control.deploy_law import StorageCurrentLoop, deploy_voltage
from kite_control.control.glider import GliderInfo
from kite_control.control.launch_profile import launch_done, launch_voltages
from kite_control.control.relay import PHASE_NONE, PHASE_REEL_IN, PHASE_REEL_OUT, LengthRelay, pitch_schedule
from kite_control.control.retrieve_law import RetrieveCurrentLoop
from kite_control.control.settings import ControllerSettings
from kite_control.control.spoiler import SpoilerLaw
from kite_control.control.stop_ramp import stop_voltages
from kite_control.control.supervision import Supervision
from kite_control.estimation.base import StateEstimate
from kite_model.contract import (  # noqa: F401 (MODE_NAMES: the modes' names for the callers of this module)
    FAULT_COMMAND_STALE,
    FAULT_NOT_ARMED,
    MODE_ADAPTIVE,
    MODE_AUTO,
    MODE_DEPLOY,
    MODE_FAULT,
    MODE_LAUNCH,
    MODE_NAMES,
    MODE_RETRIEVE,
    MODE_STOP,
)

FLYING_MODES = (MODE_DEPLOY, MODE_RETRIEVE, MODE_AUTO, MODE_ADAPTIVE)
CYCLING_MODES = (MODE_AUTO, MODE_ADAPTIVE)

# WinchSensors FAULT_* bits that are not faults for the controller: the watchdog latch and the
# not-armed hold are cleared by the controller itself (WinchCommand.arm).
DRIVER_SELF_CLEARING = FAULT_COMMAND_STALE | FAULT_NOT_ARMED
GUARD_MIN_CHANGE_V = 0.05   # the fast current guard sends a command between ticks only for a real change
ARM_WINDOW_S = 0.25


@dataclass(frozen=True)
class Demand:
    main_voltage_v: float
    storage_voltage_v: float
    pitch_setpoint_rad: float
    spoiler: float = 0.0          # spoiler set-point, 0 (retracted) - 1 (thesis 5.3)


@dataclass(frozen=True)
class Context:
    """What a mode request is judged on (defaults: the inputs of the last update())."""
    t_s: float
    state: Optional[StateEstimate]
    glider: Optional[GliderInfo]
    driver_faults: int = 0


class PhaseMachine:
    def __init__(self, settings: ControllerSettings = ControllerSettings()):
        self.settings = settings
        self.mode = MODE_STOP
        self.phase = PHASE_NONE
        self.reason = 'start-up: STOP'
        self.mode_entry_t: Optional[float] = None
        self.phase_entry_t = 0.0
        self.t_s = 0.0
        self.limit_flags = 0
        self.demand = Demand(0.0, 0.0, settings.pitch_retrieve_rad)
        self._ctx = Context(0.0, None, None, 0)
        self._old = (0.0, 0.0)            # voltages at the entry of STOP/FAULT (Figure 10.11 Vold)
        self._fault_hold = False          # FAULT holding the retrieve current (link lost) vs ramping
        self._fault_bits = 0              # LIMIT_* bits of a detection (supervision.py) that caused the FAULT
        self._after_launch: Optional[int] = None
        self._arm_t: Optional[float] = None
        self._last_t: Optional[float] = None
        self._invalid_since: Optional[float] = None
        self._pitch_base: Optional[float] = None   # ADAPTIVE's slew starts from the glider's own pitch
        self._reeling_in = False          # ADAPTIVE: the reel-in's brake has handed over to the speed loop
        self.deploy_current_now_a = settings.deploy_current_a
        self.retrieve_current_now_a = settings.retrieve_current_a
        self.pitch_deploy_now_rad = settings.pitch_deploy_rad
        self.pitch_retrieve_now_rad = settings.pitch_retrieve_rad
        self._build()

    def _build(self) -> None:
        s = self.settings
        self.limits = getattr(self, 'limits', None) or L.Limits(s)
        self.limits.settings = s
        self.storage_loop = StorageCurrentLoop(s.storage_kp_v_per_a, s.storage_ki_v_per_as, s.storage_voltage_max_v)
        self.retrieve_loop = RetrieveCurrentLoop(s.retrieve_kp_v_per_a, s.retrieve_ki_v_per_as, s.main_voltage_max_v)
        self.relay = LengthRelay(s.cable_min_m, s.cable_max_m)
        wind = getattr(self, 'adaptive', None)
        self.adaptive = AdaptivePolicy(s)
        if wind is not None:             # what ADAPTIVE learned survives a set-point change
            self.adaptive.wind, self.adaptive.pitch_in_rad = wind.wind, wind.pitch_in_rad
        spoiler = getattr(self, 'spoiler', None)
        self.spoiler = SpoilerLaw(s)
        if spoiler is not None:          # a set-point change does not jump the spoiler
            self.spoiler.fraction = spoiler.fraction
        self.accounting = getattr(self, 'accounting', None) or CycleAccounting()
        self.supervision = getattr(self, 'supervision', None) or Supervision(s)   # cable break, stall
        self.supervision.settings = s

    def set_settings(self, settings: ControllerSettings) -> None:
        """Run-time change of set-points: laws rebuilt, relay phase, cycles and limits state kept."""
        phase = self.relay.phase
        self.settings = settings
        self._build()
        self.relay.phase = phase

    # ----- operator requests -------------------------------------------------------------------
    def request_mode(self, mode: int, ctx: Optional[Context] = None,
                     after_launch: Optional[int] = None) -> Tuple[bool, str]:
        ctx = ctx or self._ctx
        refusal = self._refusal(mode, ctx)
        name = MODE_NAMES.get(mode, str(mode))
        if refusal:
            self.reason = f'{name} refused: {refusal}'
            return False, self.reason
        if mode == self.mode:
            return True, f'already in {name}'
        self._after_launch = after_launch if mode == MODE_LAUNCH else None
        self._enter(mode, ctx.t_s, f'{name}: operator request')
        if mode != MODE_STOP:
            self._arm_t = ctx.t_s
        return True, self.reason

    def _refusal(self, mode: int, ctx: Context) -> Optional[str]:
        s = self.settings
        if mode not in MODE_NAMES:
            return f'unknown mode {mode}'
        if mode == MODE_FAULT:
            return 'FAULT is entered by the controller on a fault, not on request'
        if mode == MODE_STOP:
            return None
        if self.mode == MODE_FAULT:
            return f'in FAULT ({self.reason}): request STOP first'
        st = ctx.state
        if st is None:
            return 'no winch state received yet'
        age = ctx.t_s - st.t_s
        if age > s.estimate_timeout_s:
            return f'winch state is stale ({age:.2f} s old, timeout {s.estimate_timeout_s:g} s)'
        if not st.valid:
            return 'winch state not valid yet (estimator converging)'
        faults = ctx.driver_faults & ~DRIVER_SELF_CLEARING
        if faults:
            return f'driver reports fault flags 0x{faults:x}'
        g = ctx.glider
        link = self._link_ok(ctx)
        if mode == MODE_LAUNCH:
            if self.mode != MODE_STOP:
                return f'LAUNCH only from STOP (now {MODE_NAMES[self.mode]})'
            if st.cable_length_m > s.launch_max_cable_m:
                return (f'cable {st.cable_length_m:.1f} m paid out, beyond launch_max_cable_m '
                        f'{s.launch_max_cable_m:g} m: the glider is deployed')
            if st.cable_length_m <= s.cable_hard_min_m:
                return (f'cable {st.cable_length_m:.1f} m at or below cable_hard_min_m {s.cable_hard_min_m:g} m: '
                        'nothing left to reel in')
            if g is not None and link and not g.on_ground(s.ground_altitude_m):
                return f'glider already airborne ({g.relative_altitude_m:.1f} m above the winch)'
            if s.require_autopilot and not link:
                return 'no autopilot link'
            return None
        if mode in (MODE_DEPLOY, MODE_AUTO, MODE_ADAPTIVE):
            if s.require_autopilot and not link:
                return 'no autopilot link: cannot tell whether the glider flies'
            if g is not None and link and g.on_ground(s.ground_altitude_m):
                return f'glider on the ground ({g.relative_altitude_m:.1f} m above the winch): launch first'
            if st.cable_length_m >= s.cable_hard_max_m:
                return f'cable {st.cable_length_m:.1f} m at or beyond cable_hard_max_m {s.cable_hard_max_m:g} m'
        if mode == MODE_RETRIEVE and st.cable_length_m <= s.cable_hard_min_m:
            return f'cable {st.cable_length_m:.1f} m at or below cable_hard_min_m {s.cable_hard_min_m:g} m'
        return None

    def _link_ok(self, ctx: Context) -> bool:
        g = ctx.glider
        return g is not None and g.link_ok and ctx.t_s - g.t_s <= self.settings.glider_timeout_s

    def arm_wanted(self, t_s: float) -> bool:
        """WinchCommand.arm: true for a moment after the operator (or start_mode) starts a mode."""
        return self._arm_t is not None and 0.0 <= t_s - self._arm_t < ARM_WINDOW_S

    # ----- transitions -------------------------------------------------------------------------
    def _enter(self, mode: int, t_s: float, reason: str, fault_hold: bool = False) -> None:
        self._old = (self.demand.main_voltage_v, self.demand.storage_voltage_v)
        if self.mode in CYCLING_MODES and mode not in CYCLING_MODES:
            self.accounting.abandon()
        self.mode, self.reason, self.mode_entry_t = mode, reason, t_s
        self._fault_hold = fault_hold
        self._fault_bits = 0
        self.phase = PHASE_NONE
        self._reset_loops(t_s)
        if mode in CYCLING_MODES and self._ctx.state is not None:
            self.relay.cable_max_m = self._relay_max(mode)
            self.phase = self.relay.start(self._ctx.state.cable_length_m)
        g = self._ctx.glider
        self._pitch_base = g.pitch_rad if g is not None else None

    def _relay_max(self, mode: int) -> float:
        s = self.settings
        return s.adaptive_cable_max_m if mode == MODE_ADAPTIVE and s.adaptive_cable_max_m > 0.0 else s.cable_max_m

    def _reset_loops(self, t_s: float) -> None:
        self.storage_loop.reset()
        self.retrieve_loop.reset()
        self.adaptive.start_phase()
        self.phase_entry_t = t_s

    def _fault(self, t_s: float, reason: str, hold: bool = False) -> None:
        if self.mode != MODE_FAULT:
            self._enter(MODE_FAULT, t_s, f'FAULT: {reason}', fault_hold=hold)

    @property
    def time_in_mode_s(self) -> float:
        return 0.0 if self.mode_entry_t is None else max(0.0, self.t_s - self.mode_entry_t)

    # ----- the control step --------------------------------------------------------------------
    def update(self, t_s: float, state: Optional[StateEstimate], glider: Optional[GliderInfo],
               driver_faults: int = 0) -> Demand:
        s = self.settings
        dt = 0.0 if self._last_t is None else min(max(t_s - self._last_t, 0.0), 0.5)
        self._last_t = self.t_s = t_s
        if self.mode_entry_t is None:
            self.mode_entry_t = t_s
        ctx = self._ctx = Context(t_s, state, glider, driver_faults)
        flags = 0
        # invalid (the estimator's own uncertainty, e.g. few encoder events near zero speed) is only
        # a fault when it lasts: a reversing drum passes through it every cycle
        if state is not None and not state.valid:
            self._invalid_since = t_s if self._invalid_since is None else self._invalid_since
        else:
            self._invalid_since = None
        invalid_long = self._invalid_since is not None and t_s - self._invalid_since > s.invalid_timeout_s
        stale = state is None or t_s - state.t_s > s.estimate_timeout_s or invalid_long
        if stale:
            flags |= L.LIMIT_STALE_ESTIMATE
        faults = driver_faults & ~DRIVER_SELF_CLEARING
        if faults:
            flags |= L.LIMIT_DRIVER_FAULT
        link = self._link_ok(ctx)
        if not link:
            flags |= L.LIMIT_LINK_LOST
        seen = self.supervision.update(t_s, None if stale else state, glider if link else None,
                                       self.mode in FLYING_MODES or (self.mode == MODE_FAULT and self._fault_hold),
                                       self.demand.pitch_setpoint_rad)
        flags |= (L.LIMIT_CABLE_BREAK if seen.cable_break else 0) | (L.LIMIT_STALL if seen.stall else 0)

        # safe reactions, in order of severity
        if self.mode not in (MODE_STOP, MODE_FAULT):
            if stale:
                if state is None:
                    what = 'no winch state'
                elif invalid_long:
                    what = f'winch state not valid for {t_s - self._invalid_since:.1f} s'
                else:
                    what = f'winch state {t_s - state.t_s:.2f} s old'
                self._fault(t_s, f'{what}: drives ramped to zero')
            elif faults:
                self._fault(t_s, f'driver fault flags 0x{faults:x}: drives ramped to zero')
            elif seen.cable_break:
                self._fault(t_s, f'{seen.cable_break}: drives ramped to zero')
                self._fault_bits = L.LIMIT_CABLE_BREAK      # shown while the FAULT lasts
            elif self.mode in FLYING_MODES and s.require_autopilot and not link:
                self._fault(t_s, 'autopilot link lost: holding the retrieve current', hold=True)
            elif seen.stall_fault:
                self._fault(t_s, seen.stall_fault, hold=True)
                self._fault_bits = L.LIMIT_STALL
            elif seen.stall:
                self._stall_reel_in(t_s, glider)
        elif self.mode == MODE_FAULT and self._fault_hold and (stale or faults or seen.cable_break):
            self._fault_hold = False   # a worse fault on top of a held one: ramp down after all
            self._old = (self.demand.main_voltage_v, self.demand.storage_voltage_v)
            self.mode_entry_t = t_s
            worse = 'stale winch state' if stale else ('driver fault' if faults else 'cable break')
            self.reason += f'; then {worse}: ramped to zero'
            self._fault_bits |= L.LIMIT_CABLE_BREAK if seen.cable_break else 0
        if self.mode == MODE_FAULT:
            flags |= self._fault_bits

        main_v, storage_v, pitch = self._law(t_s, dt, state, glider)
        if (state is not None and not stale and state.cable_length_m >= s.cable_hard_max_m
                and state.cable_speed_mps > 0.0 and pitch > s.cable_overrun_pitch_rad
                and (self.mode in FLYING_MODES or self.mode == MODE_FAULT)):
            # past the hard maximum and still paying out: the glider out-pulls the brake (limits.py), so it is
            # flown nose down until it stops pulling (measured: ADAPTIVE pulled 1,051 m out at the reel-in pitch)
            pitch = s.cable_overrun_pitch_rad
            if not self.reason.endswith('nose down'):
                self.reason = (f'{MODE_NAMES[self.mode]}: cable {state.cable_length_m:.1f} m past cable_hard_max_m '
                               f'{s.cable_hard_max_m:g} m and paying out: nose down')

        if state is not None and not stale:
            self.limits.observe(state.main_current_a, dt)
            x = L.LimitInput(state.cable_length_m, state.motor_speed_radps, state.main_current_a,
                             state.tension_n, state.battery_voltage_v, self.mode in FLYING_MODES
                             or (self.mode == MODE_FAULT and self._fault_hold), self.mode == MODE_LAUNCH,
                             state.cable_accel_mps2 * s.winch_ratio_per_m, state.main_applied_voltage_v,
                             self.mode == MODE_RETRIEVE or (self.mode in CYCLING_MODES and self.phase == PHASE_REEL_IN))
            main_v, storage_v, lim = self.limits.apply(main_v, storage_v, x)
            flags |= lim
            if self.mode in CYCLING_MODES:
                closed = self.accounting.update(t_s, dt, self.phase, state.mech_power_w,
                                                state.elec_power_generated_w, state.cable_length_m)
                if closed is not None:
                    self.reason = (f'cycle {closed.index}: {closed.mean_elec_power_w:.1f} W electrical, '
                                   f'{closed.mean_mech_power_w:.1f} W mechanical')
        if self.mode != MODE_STOP:
            main_v, flag = self.limits.guard(t_s, main_v)   # the raw current's window, while it holds
            flags |= flag
        self.limit_flags = flags
        reeling_in = (self.mode == MODE_ADAPTIVE and self.phase == PHASE_REEL_IN and self._reeling_in
                      and not stale)
        spoiler = self.spoiler.update(reeling_in, glider if link else None,
                                      state.cable_length_m if state is not None else 0.0, dt)
        self.demand = Demand(main_v, storage_v, pitch, spoiler)
        return self.demand

    def on_raw_reading(self, t_s: float, main_current_a: float, applied_voltage_v: float) -> Optional[float]:
        """One raw /winch/sensors reading (125 Hz) into the fast current guard (limits.py). Returns the main
        voltage to send at once, between control ticks, when the guard moves the last demand by more than
        GUARD_MIN_CHANGE_V; else None."""
        self.limits.observe_raw(t_s, main_current_a, applied_voltage_v)
        if self.mode == MODE_STOP:
            return None
        v, flag = self.limits.guard(t_s, self.demand.main_voltage_v)
        if not flag or abs(v - self.demand.main_voltage_v) <= GUARD_MIN_CHANGE_V:
            return None
        self.demand = replace(self.demand, main_voltage_v=v)
        return v

    def _law(self, t_s: float, dt: float, st: Optional[StateEstimate],
             glider: Optional[GliderInfo]) -> Tuple[float, float, float]:
        s = self.settings
        tm = t_s - self.mode_entry_t
        mode = self.mode
        if mode == MODE_STOP or (mode == MODE_FAULT and not self._fault_hold) or st is None:
            vm, vs = stop_voltages(tm, *self._old)
            # after a FAULT the stopped winch holds the tether: an airborne glider is flown as a kite on it (at the
            # retrieve pitch it sank to the ground in 75 s, measured), except after a cable break, where it flies
            # free. STOP is the operator's: the retrieve pitch, which keeps a glider on the ground there (at 10 deg
            # the wind lifted it off the braked winch: the console e2e test's LAUNCH was refused)
            kite = (mode == MODE_FAULT and not self._fault_bits & L.LIMIT_CABLE_BREAK
                    and glider is not None and not glider.on_ground(s.ground_altitude_m))
            return vm, vs, s.pitch_hold_rad if kite else self.pitch_retrieve_now_rad
        if mode == MODE_LAUNCH:
            if st.cable_length_m <= s.cable_hard_min_m:
                self._enter(MODE_STOP, t_s, f'STOP: cable at cable_hard_min_m {s.cable_hard_min_m:g} m in launch')
                return self._law(t_s, dt, st, glider)
            if launch_done(tm, s.launch_time_s) and self._after_launch is not None:
                nxt, self._after_launch = self._after_launch, None
                ok, why = self.request_mode(nxt, Context(t_s, st, glider, self._ctx.driver_faults))
                if ok:
                    self.reason = f'{MODE_NAMES[nxt]}: launch complete'
                    return self._law(t_s, dt, st, glider)
            vs, vm = launch_voltages(tm, s.launch_time_s)      # Figure 10.3
            return vm, vs, s.pitch_launch_rad
        if mode == MODE_DEPLOY and st.cable_length_m >= s.cable_hard_max_m:
            self._enter(MODE_RETRIEVE, t_s, f'RETRIEVE: cable at cable_hard_max_m {s.cable_hard_max_m:g} m')
            mode = self.mode
        if mode == MODE_RETRIEVE and st.cable_length_m <= s.cable_hard_min_m:
            self._enter(MODE_STOP, t_s, f'STOP: cable at cable_hard_min_m {s.cable_hard_min_m:g} m')
            return self._law(t_s, dt, st, glider)
        if mode == MODE_FAULT:       # link lost: hold a low tension, no generation
            return self._retrieve(st, dt, s.retrieve_current_a), self._storage(st, dt), s.pitch_retrieve_rad
        if mode == MODE_DEPLOY:
            return self._deploy(st, s.deploy_current_a), self._storage(st, dt), s.pitch_deploy_rad
        if mode == MODE_RETRIEVE:
            return self._retrieve(st, dt, s.retrieve_current_a), self._storage(st, dt), s.pitch_retrieve_rad
        # AUTO / ADAPTIVE: the relay of Figure 6.1 (ADAPTIVE reels out to its own length)
        self.relay.cable_max_m = self._relay_max(mode)
        phase = self.relay.update(st.cable_length_m)
        if mode == MODE_ADAPTIVE and s.adaptive_speed_lead_s > 0.0:
            # the estimate lags (the lag filters' delay); its acceleration extrapolates the speed
            # by that much, so the steady-law feedforwards do not fight a reversing drum
            v = st.cable_speed_mps + st.cable_accel_mps2 * s.adaptive_speed_lead_s
            st = replace(st, cable_speed_mps=v, motor_speed_radps=v * s.winch_ratio_per_m)
        if phase != self.phase:
            self.phase = phase
            self._reeling_in = False
            self._reset_loops(t_s)
        if mode == MODE_AUTO:
            self.deploy_current_now_a, self.retrieve_current_now_a = s.deploy_current_a, s.retrieve_current_a
            self.pitch_deploy_now_rad, self.pitch_retrieve_now_rad = s.pitch_deploy_rad, s.pitch_retrieve_rad
        else:
            self.adaptive.wind.update(glider, st.cable_length_m, st.cable_speed_mps, dt)
            if phase == PHASE_REEL_OUT:
                self.deploy_current_now_a = self.adaptive.reel_out_current_a(st.cable_speed_mps)
            elif not self._reeling_in and st.cable_speed_mps > s.adaptive_brake_speed_mps:
                # reel-in begins by braking the drum at the peak current (this still generates) while
                # the pitch comes down at its slew rate: with the reel-in current alone the unloaded
                # drum overruns the glider and the tether goes slack
                # (the steady law without Figure 10.8's 0 V clamp, so the pull continues through zero speed)
                pitch = self._slew(self.adaptive.pitch_in_rad, dt)
                # bumpless hand-over: the reel-in speed loop will start from its highest current
                self.adaptive.reel_in_loop.reset(s.adaptive_reel_in_current_max_a)
                v = s.motor_k_e_vs_per_rad * st.motor_speed_radps - s.motor_resistance_ohm * s.main_current_peak_a
                return v, self._storage(st, dt), pitch
            else:
                self._reeling_in = True     # the brake is over for this reel-in, even if the drum slows again
                self.retrieve_current_now_a = self.adaptive.reel_in_current_a(st.cable_speed_mps,
                                                                              st.battery_voltage_v, dt)
                self.pitch_retrieve_now_rad = self.adaptive.trim_reel_in_pitch(st.tension_n, glider, dt)
            self.pitch_deploy_now_rad = self.adaptive.pitch_out_rad()
        pitch = pitch_schedule(phase, self.pitch_deploy_now_rad, self.pitch_retrieve_now_rad)   # Figure 6.4
        if mode == MODE_ADAPTIVE:
            pitch = self._slew(self.adaptive.airspeed_guard(pitch, glider), dt)
        if phase == PHASE_REEL_OUT:
            if mode == MODE_ADAPTIVE and st.motor_speed_radps < 0.0:
                # still reeling in after the switch: no torque (V = back emf; the tension floor adds
                # its small pull) so the glider's pull reverses the drum, instead of Figure 10.8's
                # 0 V, which brakes at K_e*omega/R (up to the peak) against a glider that pulls too
                return s.motor_k_e_vs_per_rad * st.motor_speed_radps, self._storage(st, dt), pitch
            return self._deploy(st, self.deploy_current_now_a), self._storage(st, dt), pitch
        return self._retrieve(st, dt, self.retrieve_current_now_a), self._storage(st, dt), pitch

    def _stall_reel_in(self, t_s: float, glider: Optional[GliderInfo]) -> None:
        """Stall (supervision.py): reel in at the retrieve current and pitch; the pull raises the apparent wind."""
        why = f'glider stall (airspeed {glider.airspeed_mps:.1f} m/s): reel-in at the retrieve current'
        if self.mode == MODE_DEPLOY:
            self._enter(MODE_RETRIEVE, t_s, f'RETRIEVE: {why}')
        elif self.mode in CYCLING_MODES and self.relay.phase == PHASE_REEL_OUT:
            self.relay.phase = PHASE_REEL_IN       # the relay's own turn, early; the cycle goes on from there
            self.reason = f'{MODE_NAMES[self.mode]}: {why}'

    def _slew(self, pitch: float, dt: float) -> float:
        """ADAPTIVE's pitch set-point is slew-limited: a step unloads the tether faster than the drum stops."""
        step = self.settings.adaptive_pitch_rate_rad_per_s * dt
        last = self.demand.pitch_setpoint_rad if self._pitch_base is None else self._pitch_base
        self._pitch_base = None
        return min(last + step, max(last - step, pitch))

    def _deploy(self, st: StateEstimate, current_mag_a: float) -> float:
        s = self.settings
        return deploy_voltage(st.motor_speed_radps, -current_mag_a, s.motor_resistance_ohm, s.motor_k_e_vs_per_rad)

    def _retrieve(self, st: StateEstimate, dt: float, current_mag_a: float) -> float:
        s = self.settings
        return self.retrieve_loop.update(-current_mag_a, st.main_current_a, st.motor_speed_radps,
                                         s.motor_resistance_ohm, s.motor_k_e_vs_per_rad, dt)

    def _storage(self, st: StateEstimate, dt: float) -> float:
        # the drum pulls the cable back (reel-in torque): negative in the pay-out convention
        return self.storage_loop.update(-self.settings.storage_current_a, st.storage_current_a, dt)

    # ----- status ------------------------------------------------------------------------------
    def status(self) -> dict:
        s = self.settings
        acc = self.accounting
        last = acc.last.as_dict() if acc.last else None
        if self.mode != MODE_ADAPTIVE:        # ADAPTIVE reports what it chose, the rest the settings
            self.deploy_current_now_a, self.retrieve_current_now_a = s.deploy_current_a, s.retrieve_current_a
            self.pitch_deploy_now_rad, self.pitch_retrieve_now_rad = s.pitch_deploy_rad, s.pitch_retrieve_rad
        return {
            'mode': self.mode, 'phase': self.phase, 'mode_name': MODE_NAMES[self.mode],
            'time_in_mode_s': self.time_in_mode_s,
            'deploy_current_a': self.deploy_current_now_a, 'retrieve_current_a': self.retrieve_current_now_a,
            'storage_current_a': s.storage_current_a, 'launch_time_s': s.launch_time_s,
            'cable_min_m': s.cable_min_m, 'cable_max_m': self._relay_max(self.mode),
            'pitch_deploy_rad': self.pitch_deploy_now_rad, 'pitch_retrieve_rad': self.pitch_retrieve_now_rad,
            'pitch_setpoint_rad': self.demand.pitch_setpoint_rad, 'spoiler': self.demand.spoiler,
            'main_voltage_cmd_v': self.demand.main_voltage_v, 'storage_voltage_cmd_v': self.demand.storage_voltage_v,
            'cycle_count': acc.count, 'last_cycle': last, 'cycles': acc.as_list(),
            'limit_flags': self.limit_flags, 'last_transition_reason': self.reason,
        }
