"""HEARTBEAT -> the link monitor (only the autopilot's: our target system, not a ground station)."""
from __future__ import annotations

from kite_control.mavlink import mavlink


def handle(msg, ctx, now_s: float) -> set:
    if msg.get_srcSystem() != ctx.target_system or msg.type == mavlink.MAV_TYPE_GCS:
        return set()
    if ctx.target_component and msg.get_srcComponent() != ctx.target_component:
        return set()
    changed = ctx.link.heartbeat(now_s)
    ctx.glider.extra['autopilot_type'] = msg.type
    ctx.glider.extra['system_status'] = msg.system_status
    return {'link'} if changed else set()
