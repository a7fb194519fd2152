"""COMMAND_ACK -> whoever waits for it (the cable release).

Only the autopilot's acks reach here (sources.py); an ack addressed to another ground station
(MAVLink 2's target_system/target_component, 0 when the autopilot leaves them out) answers nothing
of ours and is counted instead.
"""
from __future__ import annotations


def handle(msg, ctx, now_s: float) -> set:
    if msg.get_srcSystem() != ctx.target_system:
        return set()
    to_system, to_component = getattr(msg, 'target_system', 0), getattr(msg, 'target_component', 0)
    if (to_system and to_system != ctx.own_system) or (to_component and to_component != ctx.own_component):
        ctx.acks_for_others += 1
        return set()
    ctx.acks.deliver(msg.command, msg.result, now_s)
    return set()
