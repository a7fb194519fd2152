"""SYS_STATUS -> the autopilot battery voltage in GliderState."""
from __future__ import annotations

from kite_control.mavlink.telemetry import NAN

_NOT_SENT = 65535  # UINT16_MAX: voltage not sent by the autopilot


def handle(msg, ctx, now_s: float) -> set:
    ctx.glider.battery_voltage_v = NAN if msg.voltage_battery == _NOT_SENT else msg.voltage_battery * 1e-3  # mV
    ctx.glider.extra['sensors_health'] = msg.onboard_control_sensors_health
    return {'state'}
