"""The phase machine: STOP, LAUNCH, DEPLOY, RETRIEVE, AUTO, ADAPTIVE, FAULT (thesis 10.1-10.3, Ch. 6).

update() is called at the control rate with the latest estimate, glider telemetry and driver fault
bits, and returns the Demand on the two drives and the pitch set-point. Every mode's clock (and
the phase clock within AUTO/ADAPTIVE) restarts on entry, and every PI integrator is reset on
every mode or phase change (thesis 10.3.3). Its rooms: requests.py (what may be asked for),
reactions.py (the ladder of safe reactions, docs/controller.md), the laws (launch_profile.py,
drives.py, cycle.py with adaptive.py, stop_ramp.py), overrun.py, limits.py and cycles.py.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional, Tuple

from kite_control.control import limits as L
from kite_control.control.cycle import Cycle, SetPoints
from kite_control.control.cycles import CycleAccounting
from kite_control.control.drives import Drives
from kite_control.control.envelope import Envelope
from kite_control.control.glider import GliderInfo
from kite_control.control.launch_profile import launch_done, launch_voltages
from kite_control.control.overhead import OverheadGuard
from kite_control.control.overrun import overrun_pitch
from kite_control.control.reactions import FAULT, STALL, Inputs, Reactions, stall_reason
from kite_control.control.requests import DRIVER_SELF_CLEARING, Context, refusal  # noqa: F401 (re-exported)
from kite_control.control.settings import ControllerSettings
from kite_control.control.spoiler import SpoilerLaw
from kite_control.control.stop_ramp import stop_voltages
from kite_control.estimation.base import StateEstimate
from kite_model.contract import (  # noqa: F401 (the modes, for the callers of this module)
    LIMIT_CABLE_BREAK,
    LIMIT_OVERHEAD,
    MODE_ADAPTIVE,
    MODE_AUTO,
    MODE_DEPLOY,
    MODE_FAULT,
    MODE_LAUNCH,
    MODE_NAMES,
    MODE_RETRIEVE,
    MODE_STOP,
    PHASE_NONE,
    PHASE_REEL_IN,
    PHASE_REEL_OUT,
)

FLYING_MODES = (MODE_DEPLOY, MODE_RETRIEVE, MODE_AUTO, MODE_ADAPTIVE)
CYCLING_MODES = (MODE_AUTO, MODE_ADAPTIVE)
GUARD_MIN_CHANGE_V = 0.05   # the fast current guard sends a command between ticks only for a real change
ARM_WINDOW_S = 0.5          # WinchCommand.arm is held this long after a mode is started


@dataclass(frozen=True)
class Demand:
    main_voltage_v: float
    storage_voltage_v: float
    pitch_setpoint_rad: float
    spoiler: float = 0.0          # spoiler set-point, 0 (retracted) - 1 (thesis 5.3)


class PhaseMachine:
    def __init__(self, settings: ControllerSettings = ControllerSettings()):
        self.settings = settings
        self.mode = MODE_STOP
        self.reason = 'start-up: STOP'
        self.mode_entry_t: Optional[float] = None
        self.phase_entry_t = 0.0
        self.t_s = 0.0
        self.limit_flags = 0
        self.demand = Demand(0.0, 0.0, settings.cycle.pitch_retrieve_rad)
        self._ctx = Context(0.0, None, None, 0)
        self._law_pitch = self.demand.pitch_setpoint_rad
        self._old = (0.0, 0.0)            # voltages at the entry of STOP/FAULT (Figure 10.11 Vold)
        self._fault_hold = False          # FAULT holding the retrieve current (link lost) vs ramping
        self._early_reel_out = False      # AUTO's over-the-winch guard ended the last reel-in (overhead.py)
        self._fault_bits = 0              # LIMIT_* bits of a detection (supervision.py) that caused the FAULT
        self._after_launch: Optional[int] = None
        self._arm_t: Optional[float] = None
        self._last_t: Optional[float] = None
        self._build()

    def _build(self) -> None:
        s = self.settings
        self.limits = getattr(self, 'limits', None) or L.Limits(s.limits, s.winch)
        self.limits.set_settings(s.limits, s.winch)
        self.drives = Drives(s.winch, s.cycle, s.limits)
        old = getattr(self, 'cycle', None)
        self.cycle = Cycle(s, self.drives)
        if old is not None:              # what the cycle learned survives a set-point change
            self.cycle.carry_over(old)
        spoiler = getattr(self, 'spoiler', None)
        self.spoiler = SpoilerLaw(s.spoiler)
        if spoiler is not None:          # a set-point change does not jump the spoiler
            self.spoiler.fraction = spoiler.fraction
        self.accounting = getattr(self, 'accounting', None) or CycleAccounting()
        old_env = getattr(self, 'envelope', None)
        self.envelope = Envelope(s.envelope, s.winch)
        if old_env is not None:          # the trim and the spread it learnt survive a set-point change
            self.envelope.trim_rad, self.envelope.spread = old_env.trim_rad, old_env.spread
        self.overhead = getattr(self, 'overhead', None) or OverheadGuard(s.overhead)
        self.overhead.s = s.overhead     # a set-point change mid reel-in keeps what the reel-in has seen
        self.reactions = getattr(self, 'reactions', None) or Reactions(s)
        self.reactions.settings = self.reactions.supervision.settings = s

    def set_settings(self, settings: ControllerSettings) -> None:
        """Run-time change of set-points: laws rebuilt, relay phase, cycles and limits state kept."""
        self.settings = settings
        self._build()

    @property
    def phase(self) -> int:
        return self.cycle.phase if self.mode in CYCLING_MODES else PHASE_NONE

    @property
    def adaptive(self):
        return self.cycle.adaptive


    # ----- operator requests -------------------------------------------------------------------
    def request_mode(self, mode: int, ctx: Optional[Context] = None,
                     after_launch: Optional[int] = None) -> Tuple[bool, str]:
        ctx = self._ctx = ctx or self._ctx     # the freshest inputs: the new mode starts from them
        why = refusal(mode, self.mode, self.reason, ctx, self.settings)
        name = MODE_NAMES.get(mode, str(mode))
        if why:
            self.reason = f'{name} refused: {why}'
            return False, self.reason
        if mode == self.mode:
            return True, f'already in {name}'
        self._after_launch = after_launch if mode == MODE_LAUNCH else None
        self._enter(mode, ctx.t_s, f'{name}: operator request')
        if mode != MODE_STOP:
            self._arm_t = ctx.t_s
        return True, self.reason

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
        self.cycle.phase = PHASE_NONE
        self.cycle.reset_loops()
        self.phase_entry_t = t_s
        if mode in CYCLING_MODES and self._ctx.state is not None:
            self.cycle.start(mode, self._ctx.state.cable_length_m)
        self.cycle.slew.start(self._ctx.glider)

    def _fault(self, t_s: float, reason: str, hold: bool = False, bits: int = 0) -> None:
        if self.mode != MODE_FAULT:
            self._enter(MODE_FAULT, t_s, f'FAULT: {reason}', fault_hold=hold)
            self._fault_bits = bits                 # shown while the FAULT lasts

    @property
    def time_in_mode_s(self) -> float:
        return 0.0 if self.mode_entry_t is None else max(0.0, self.t_s - self.mode_entry_t)

    # ----- the control step --------------------------------------------------------------------
    def update(self, t_s: float, state: Optional[StateEstimate], glider: Optional[GliderInfo],
               driver_faults: int = 0) -> Demand:
        dt = 0.0 if self._last_t is None else min(max(t_s - self._last_t, 0.0), 0.5)
        self._last_t = self.t_s = t_s
        if self.mode_entry_t is None:
            self.mode_entry_t = t_s
        ctx = self._ctx = Context(t_s, state, glider, driver_faults)
        inp = self.reactions.read(ctx, self._pulling(), self.demand.pitch_setpoint_rad)
        self._react(inp, ctx, glider)
        flags = inp.flags | (self._fault_bits if self.mode == MODE_FAULT else 0) | self._overhead(inp, ctx)
        main_v, storage_v, pitch = self._law(t_s, dt, state, glider)
        self._law_pitch = pitch           # the laws slew from their own last pitch, not from the trimmed one
        fresh = state if state is not None and not inp.stale else None
        pitch, pitch_flags = _pitch_rules(self, pitch, fresh, dt)
        flags |= pitch_flags
        if fresh is not None:
            main_v, storage_v, lim = self._limit(fresh, main_v, storage_v, dt)
            flags |= lim
            self._account(t_s, dt, fresh)
        if self.mode != MODE_STOP:
            main_v, flag = self.limits.guard(t_s, main_v)   # the raw current's window, while it holds
            flags |= flag
        self.limit_flags = flags
        reeling_in = self.mode == MODE_ADAPTIVE and self.phase == PHASE_REEL_IN and self.cycle.reeling_in
        spoiler = self.spoiler.update(reeling_in and fresh is not None, glider if inp.link else None,
                                      state.cable_length_m if state is not None else 0.0, dt)
        self.demand = Demand(main_v, storage_v, pitch, spoiler)
        return self.demand

    def _pulling(self) -> bool:
        """A mode that pulls on a flying glider: the flying modes, or FAULT holding the retrieve law."""
        return self.mode in FLYING_MODES or (self.mode == MODE_FAULT and self._fault_hold)

    def _react(self, inp: Inputs, ctx: Context, glider: Optional[GliderInfo]) -> None:
        """The safe reactions, in order of severity (reactions.py)."""
        running = self.mode not in (MODE_STOP, MODE_FAULT)
        holding = self.mode == MODE_FAULT and self._fault_hold
        r = self.reactions.decide(inp, ctx, running, self.mode in FLYING_MODES, holding)
        if r is None:
            return
        if r.kind == FAULT:
            self._fault(ctx.t_s, r.reason, r.hold, r.bits)
        elif r.kind == STALL:
            self._stall_reel_in(ctx.t_s, glider)
        else:                          # a worse fault on top of a held one: ramp down after all
            self._fault_hold = False
            self._old = (self.demand.main_voltage_v, self.demand.storage_voltage_v)
            self.mode_entry_t = ctx.t_s
            self.reason += r.reason
            self._fault_bits |= r.bits

    def _overhead(self, inp: Inputs, ctx: Context) -> int:
        """AUTO's over-the-winch guard (overhead.py): a reel-in that has carried the glider past the winch ends
        early, if the reel-out has room before the relay's maximum (else the relay would turn it back).
        LIMIT_OVERHEAD while the guard calls for it and through the reel-out it started."""
        st, relay = ctx.state, self.cycle.relay
        fresh = self.mode == MODE_AUTO and not inp.stale and inp.link and st is not None
        why = self.overhead.update(ctx.t_s, fresh and relay.phase == PHASE_REEL_IN,
                                   ctx.glider if fresh else None, st.cable_length_m if fresh else 0.0,
                                   self.settings.reactions.ground_altitude_m)
        if why is not None and st.cable_length_m < relay.cable_max_m:
            relay.phase = PHASE_REEL_OUT    # the relay's own turn, early; the cycle goes on from there
            self.reason = f'AUTO: {why}'
            self._early_reel_out = True
        elif self.mode != MODE_AUTO or relay.phase == PHASE_REEL_IN:
            self._early_reel_out = False
        return LIMIT_OVERHEAD if why is not None or self._early_reel_out else 0

    def _limit(self, state: StateEstimate, main_v: float, storage_v: float,
               dt: float) -> Tuple[float, float, int]:
        self.limits.observe(state.main_current_a, dt)
        reel_in = _reeling_in(self)
        x = L.LimitInput(state.cable_length_m, state.motor_speed_radps, state.main_current_a, state.tension_n,
                         state.battery_voltage_v, self._pulling(), self.mode == MODE_LAUNCH,
                         state.cable_accel_mps2 * self.settings.winch.winch_ratio_per_m,
                         state.main_applied_voltage_v, reel_in, _adaptive_tension_max(self))
        return self.limits.apply(main_v, storage_v, x)

    def _account(self, t_s: float, dt: float, state: StateEstimate) -> None:
        if self.mode not in CYCLING_MODES:
            return
        closed = self.accounting.update(t_s, dt, self.phase, state.mech_power_w, state.elec_power_generated_w,
                                        state.cable_length_m)
        if closed is not None:
            self.reason = (f'cycle {closed.index}: {closed.mean_elec_power_w:.1f} W electrical, '
                           f'{closed.mean_mech_power_w:.1f} W mechanical')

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

    # ----- the laws ----------------------------------------------------------------------------
    def _law(self, t_s: float, dt: float, st: Optional[StateEstimate],
             glider: Optional[GliderInfo]) -> Tuple[float, float, float]:
        s, mode = self.settings, self.mode
        if mode == MODE_STOP or (mode == MODE_FAULT and not self._fault_hold) or st is None:
            return self._stopped(t_s, glider)
        if mode == MODE_LAUNCH:
            return self._launch(t_s, dt, st, glider)
        lim = s.limits
        if mode == MODE_DEPLOY and st.cable_length_m >= lim.cable_hard_max_m:
            self._enter(MODE_RETRIEVE, t_s, f'RETRIEVE: cable at limits.cable_hard_max_m {lim.cable_hard_max_m:g} m')
            mode = self.mode
        if mode == MODE_RETRIEVE and st.cable_length_m <= lim.cable_hard_min_m:
            self._enter(MODE_STOP, t_s, f'STOP: cable at limits.cable_hard_min_m {lim.cable_hard_min_m:g} m')
            return self._law(t_s, dt, st, glider)
        c, d = s.cycle, self.drives
        if mode in (MODE_FAULT, MODE_RETRIEVE):   # FAULT holding (link lost): a low tension, no generation
            return d.retrieve(st, dt, c.retrieve_current_a), d.storage(st, dt), c.pitch_retrieve_rad
        if mode == MODE_DEPLOY:
            return d.deploy(st, c.deploy_current_a), d.storage(st, dt), c.pitch_deploy_rad
        main_v, storage_v, pitch, turned = self.cycle.step(mode, dt, st, glider, self._law_pitch)
        if turned:
            self.phase_entry_t = t_s
        return main_v, storage_v, pitch

    def _stopped(self, t_s: float, glider: Optional[GliderInfo]) -> Tuple[float, float, float]:
        """STOP and a ramping FAULT: Figure 10.12's ramp from the last voltages. After a FAULT an airborne glider
        is flown as a kite on the stopped winch (it sinks at the retrieve pitch), except after a cable break;
        STOP keeps the retrieve pitch, which keeps a glider on the ground there."""
        vm, vs = stop_voltages(t_s - self.mode_entry_t, *self._old)
        r = self.settings.reactions
        kite = (self.mode == MODE_FAULT and not self._fault_bits & LIMIT_CABLE_BREAK
                and glider is not None and not glider.on_ground(r.ground_altitude_m))
        return vm, vs, r.pitch_hold_rad if kite else self.cycle.now.pitch_retrieve_rad

    def _launch(self, t_s: float, dt: float, st: StateEstimate,
                glider: Optional[GliderInfo]) -> Tuple[float, float, float]:
        s, tm = self.settings, t_s - self.mode_entry_t
        if st.cable_length_m <= s.limits.cable_hard_min_m:
            self._enter(MODE_STOP, t_s, f'STOP: cable at limits.cable_hard_min_m {s.limits.cable_hard_min_m:g} m '
                                        'in launch')
            return self._law(t_s, dt, st, glider)
        if launch_done(tm, s.launch.time_s) and self._after_launch is not None:
            nxt, self._after_launch = self._after_launch, None
            ok, _ = self.request_mode(nxt, Context(t_s, st, glider, self._ctx.driver_faults))
            if ok:
                self.reason = f'{MODE_NAMES[nxt]}: launch complete'
                return self._law(t_s, dt, st, glider)
        vs, vm = launch_voltages(tm, s.launch.time_s)      # Figure 10.3
        return vm, vs, s.launch.pitch_rad

    def _stall_reel_in(self, t_s: float, glider: Optional[GliderInfo]) -> None:
        """Stall (supervision.py): reel in at the retrieve current and pitch; the pull raises the apparent wind."""
        why = stall_reason(glider)
        if self.mode == MODE_DEPLOY:
            self._enter(MODE_RETRIEVE, t_s, f'RETRIEVE: {why}')
        elif self.mode in CYCLING_MODES and self.cycle.relay.phase == PHASE_REEL_OUT:
            self.cycle.relay.phase = PHASE_REEL_IN   # the relay's own turn, early; the cycle goes on from there
            self.reason = f'{MODE_NAMES[self.mode]}: {why}'

    def status(self) -> dict:
        """What /controller/status reports (field names as ControllerStatus)."""
        if self.mode != MODE_ADAPTIVE:        # ADAPTIVE reports what it chose, the rest the settings
            self.cycle.now = SetPoints.of(self.settings)
        return _status(self)


def _reel_out_pitch(pm: PhaseMachine) -> Optional[float]:
    """The law's reel-out pitch set-point while it reels out, else None."""
    if pm.mode == MODE_DEPLOY:
        return pm.settings.cycle.pitch_deploy_rad
    if pm.mode in CYCLING_MODES and pm.phase == PHASE_REEL_OUT:
        return pm.cycle.now.pitch_deploy_rad
    return None


def _adaptive_tension_max(pm: PhaseMachine) -> float:
    """ADAPTIVE's own tension bound (adaptive.tension_max_n), 0 in the other modes."""
    return pm.settings.adaptive.tension_max_n if pm.mode == MODE_ADAPTIVE else 0.0


def _reeling_in(pm: PhaseMachine) -> bool:
    return pm.mode == MODE_RETRIEVE or (pm.mode in CYCLING_MODES and pm.phase == PHASE_REEL_IN)


def _pitch_rules(pm: PhaseMachine, pitch: float, fresh: Optional[StateEstimate], dt: float) -> Tuple[float, int]:
    """The law's pitch through the reel-out governor and the cable-overrun override; (pitch, LIMIT_* flags)."""
    flags = 0
    if pm.mode in FLYING_MODES:
        governed = pm.settings.envelope.enabled or _adaptive_tension_max(pm) > 0.0
        pitch, flags = pm.envelope.pitch(pitch, _reel_out_pitch(pm) if governed else None, fresh, dt,
                                         _adaptive_tension_max(pm))
    if pm.mode == MODE_ADAPTIVE and pm.cycle.airspeed_low:
        flags |= L.LIMIT_AIRSPEED_LOW
    if pm.mode not in FLYING_MODES and pm.mode != MODE_FAULT:
        return pitch, flags
    nose_down, reason = overrun_pitch(fresh, pitch, pm.settings.limits, MODE_NAMES[pm.mode])
    if reason and not pm.reason.endswith('nose down'):
        pm.reason = reason
    return nose_down, flags


def _status(pm: PhaseMachine) -> dict:
    s, acc, now = pm.settings, pm.accounting, pm.cycle.now
    return {
        'mode': pm.mode, 'phase': pm.phase, 'mode_name': MODE_NAMES[pm.mode], 'time_in_mode_s': pm.time_in_mode_s,
        'deploy_current_a': now.deploy_current_a, 'retrieve_current_a': now.retrieve_current_a,
        'storage_current_a': s.cycle.storage_current_a, 'launch_time_s': s.launch.time_s,
        'cable_min_m': s.cycle.cable_min_m, 'cable_max_m': pm.cycle.relay_max(pm.mode),
        'pitch_deploy_rad': now.pitch_deploy_rad, 'pitch_retrieve_rad': now.pitch_retrieve_rad,
        'pitch_setpoint_rad': pm.demand.pitch_setpoint_rad, 'spoiler': pm.demand.spoiler,
        'main_voltage_cmd_v': pm.demand.main_voltage_v, 'storage_voltage_cmd_v': pm.demand.storage_voltage_v,
        'cycle_count': acc.count, 'last_cycle': acc.last.as_dict() if acc.last else None,
        'cycles': acc.as_list(), 'limit_flags': pm.limit_flags, 'last_transition_reason': pm.reason,
    }
