"""COMMAND_ACK -> whoever waits for it (the cable release)."""
from __future__ import annotations


def handle(msg, ctx, now_s: float) -> set:
    if msg.get_srcSystem() == ctx.target_system:
        ctx.acks.deliver(msg.command, msg.result, now_s)
    return set()
