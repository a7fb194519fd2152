"""ATTITUDE -> sensor_msgs/Imu (ENU/FLU) and the attitude fields of GliderState (NED/FRD)."""
from __future__ import annotations

import math

from kite_control.mavlink.telemetry import ImuData, ned_frd_to_enu_flu, quat_from_euler


def handle(msg, ctx, now_s: float) -> set:
    values = (msg.roll, msg.pitch, msg.yaw, msg.rollspeed, msg.pitchspeed, msg.yawspeed)
    if not all(math.isfinite(v) for v in values):
        ctx.rejected('ATTITUDE', 'non-finite angle or rate')
        return set()
    g = ctx.glider
    g.roll_rad, g.pitch_rad, g.yaw_rad = msg.roll, msg.pitch, msg.yaw
    g.roll_rate_radps, g.pitch_rate_radps, g.yaw_rate_radps = msg.rollspeed, msg.pitchspeed, msg.yawspeed
    g.autopilot_time_boot_ms = msg.time_boot_ms
    # FRD body rates to FLU: y and z flip
    g.imu = ImuData(quat_from_euler(*ned_frd_to_enu_flu(msg.roll, msg.pitch, msg.yaw)),
                    (msg.rollspeed, -msg.pitchspeed, -msg.yawspeed), now_s)
    return {'imu', 'state'}
