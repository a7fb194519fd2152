"""The glider as its autopilot reports it, and the frame conversions of its attitude (plain Python).

MAVLink attitude is aircraft NED/FRD (pitch nose-up positive, yaw clockwise from north); GliderState
keeps those angles. sensor_msgs/Imu follows REP-103 (ENU world, FLU body) as MAVROS does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Tuple

Quat = Tuple[float, float, float, float]  # (x, y, z, w)

NAN = float('nan')


def quat_from_euler(roll: float, pitch: float, yaw: float) -> Quat:
    """Z-Y-X (yaw, pitch, roll) Euler angles to a unit quaternion (x, y, z, w)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def euler_from_quat(q: Quat) -> Tuple[float, float, float]:
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def ned_frd_to_enu_flu(roll: float, pitch: float, yaw: float) -> Tuple[float, float, float]:
    """Aircraft Euler angles (NED/FRD) to REP-103 ones (ENU/FLU): the body y and z axes flip, and yaw
    is measured counter-clockwise from east."""
    yaw_enu = math.atan2(math.sin(math.pi / 2 - yaw), math.cos(math.pi / 2 - yaw))
    return roll, -pitch, yaw_enu


@dataclass
class ImuData:
    orientation: Quat                                  # ENU/FLU
    angular_velocity: Tuple[float, float, float]       # FLU, rad/s
    received_s: float                                  # bridge clock when the frame was decoded


@dataclass
class FixData:
    latitude_deg: float
    longitude_deg: float
    altitude_m: float                                  # above mean sea level (MAVLink alt), m
    received_s: float


@dataclass
class GliderTelemetry:
    """Fields of kite_interfaces/GliderState, NaN until the message carrying them has arrived."""
    roll_rad: float = NAN
    pitch_rad: float = NAN
    yaw_rad: float = NAN
    roll_rate_radps: float = NAN
    pitch_rate_radps: float = NAN
    yaw_rate_radps: float = NAN
    latitude_deg: float = NAN
    longitude_deg: float = NAN
    altitude_m: float = NAN
    relative_altitude_m: float = NAN
    velocity_north_mps: float = NAN
    velocity_east_mps: float = NAN
    velocity_down_mps: float = NAN
    airspeed_mps: float = NAN
    groundspeed_mps: float = NAN
    climb_rate_mps: float = NAN
    heading_deg: float = NAN
    battery_voltage_v: float = NAN
    pitch_setpoint_rad: float = NAN
    imu: ImuData = None
    fix: FixData = None
    autopilot_time_boot_ms: int = 0
    last_update_s: float = NAN
    extra: dict = field(default_factory=dict)
