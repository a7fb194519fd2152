"""Mode requests: what the operator (or start_mode) may ask for, and why a request is refused."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from kite_control.control.glider import GliderInfo
from kite_control.control.settings import ControllerSettings
from kite_control.estimation.base import StateEstimate
from kite_model import contract as C

# WinchSensors FAULT_* bits that are not faults for the controller: the watchdog latch and the
# not-armed hold are cleared by the controller itself (WinchCommand.arm).
DRIVER_SELF_CLEARING = C.FAULT_COMMAND_STALE | C.FAULT_NOT_ARMED


@dataclass(frozen=True)
class Context:
    """What a mode request is judged on (defaults: the inputs of the last update())."""
    t_s: float
    state: Optional[StateEstimate]
    glider: Optional[GliderInfo]
    driver_faults: int = 0


def link_ok(ctx: Context, glider_timeout_s: float) -> bool:
    g = ctx.glider
    return g is not None and g.link_ok and ctx.t_s - g.t_s <= glider_timeout_s


def refusal(mode: int, now_mode: int, now_reason: str, ctx: Context, s: ControllerSettings) -> Optional[str]:
    """Why `mode` cannot be entered from `now_mode` with these inputs; None if it can."""
    if mode not in C.MODE_NAMES:
        return f'unknown mode {mode}'
    if mode == C.MODE_FAULT:
        return 'FAULT is entered by the controller on a fault, not on request'
    if mode == C.MODE_STOP:
        return None
    if now_mode == C.MODE_FAULT:
        return f'in FAULT ({now_reason}): request STOP first'
    return _input_refusal(ctx, s) or _mode_refusal(mode, now_mode, ctx, s)


def _input_refusal(ctx: Context, s: ControllerSettings) -> Optional[str]:
    st = ctx.state
    if st is None:
        return 'no winch state received yet'
    age = ctx.t_s - st.t_s
    if age > s.reactions.estimate_timeout_s:
        return f'winch state is stale ({age:.2f} s old, timeout {s.reactions.estimate_timeout_s:g} s)'
    if not st.valid:
        return 'winch state not valid yet (estimator converging)'
    faults = ctx.driver_faults & ~DRIVER_SELF_CLEARING
    if faults:
        return f'driver reports fault flags 0x{faults:x}'
    return None


def _mode_refusal(mode: int, now_mode: int, ctx: Context, s: ControllerSettings) -> Optional[str]:
    st, g, r, lim = ctx.state, ctx.glider, s.reactions, s.limits
    link = link_ok(ctx, r.glider_timeout_s)
    if mode == C.MODE_LAUNCH:
        if now_mode != C.MODE_STOP:
            return f'LAUNCH only from STOP (now {C.MODE_NAMES[now_mode]})'
        if st.cable_length_m > s.launch.max_cable_m:
            return (f'cable {st.cable_length_m:.1f} m paid out, beyond launch.max_cable_m '
                    f'{s.launch.max_cable_m:g} m: the glider is deployed')
        if st.cable_length_m <= lim.cable_hard_min_m:
            return (f'cable {st.cable_length_m:.1f} m at or below limits.cable_hard_min_m {lim.cable_hard_min_m:g} m: '
                    'nothing left to reel in')
        if g is not None and link and not g.on_ground(r.ground_altitude_m):
            return f'glider already airborne ({g.relative_altitude_m:.1f} m above the winch)'
        return 'no autopilot link' if r.require_autopilot and not link else None
    if mode in (C.MODE_DEPLOY, C.MODE_AUTO, C.MODE_ADAPTIVE):
        if r.require_autopilot and not link:
            return 'no autopilot link: cannot tell whether the glider flies'
        if g is not None and link and g.on_ground(r.ground_altitude_m):
            return f'glider on the ground ({g.relative_altitude_m:.1f} m above the winch): launch first'
        if st.cable_length_m >= lim.cable_hard_max_m:
            return f'cable {st.cable_length_m:.1f} m at or beyond limits.cable_hard_max_m {lim.cable_hard_max_m:g} m'
    if mode == C.MODE_RETRIEVE and st.cable_length_m <= lim.cable_hard_min_m:
        return f'cable {st.cable_length_m:.1f} m at or below limits.cable_hard_min_m {lim.cable_hard_min_m:g} m'
    return None
