"""The MP2028 autopilot as a ground station sees it over MAVLink 2 (plain Python, no rclpy).

Telemetry is built from the plant's truth: HEARTBEAT at 1 Hz; ATTITUDE, VFR_HUD,
GLOBAL_POSITION_INT and SYS_STATUS at the telemetry rate (the MP2028's 5 Hz, thesis Table 8.4,
or faster when asked with MAV_CMD_SET_MESSAGE_INTERVAL). Input: the pitch set-point from
SET_ATTITUDE_TARGET and the cable release from MAV_CMD_DO_SET_SERVO, answered with COMMAND_ACK.

The transport is anything with recv() -> bytes ('' when nothing is waiting) and write(bytes):
a pymavlink `mavutil.mavlink_connection(url)` is one. Encoding and decoding use pymavlink's
MAVLink 2 `common` dialect object of our own, so the global dialect of mavutil does not matter.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Optional, Protocol, Tuple

from pymavlink.dialects.v20 import common as mavlink

from kite_model.contract import EVENT_CRASH, EVENT_ON_GROUND
from kite_model.contract import SIM_FAULT_LINK_LOSS as FAULT_LINK_LOSS

SYSTEM_ID = 1       # the autopilot (the bridge is a GCS: system 255, component 190)
COMPONENT_ID = 1
EARTH_RADIUS_M = 6378137.0  # WGS-84 equatorial radius: flat-earth lat/lon over a 1 km tether is exact enough
MAX_DATAGRAMS_PER_POLL = 200          # a flood cannot starve the step loop

TELEMETRY_IDS = (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_VFR_HUD,
                 mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mavlink.MAVLINK_MSG_ID_SYS_STATUS)
# What the MP2028 reports as present, enabled and healthy (its sensor list, thesis Table 8.4).
SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
           | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
           | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
           | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION)


class Transport(Protocol):
    def recv(self, n: Optional[int] = None) -> bytes: ...
    def write(self, buf: bytes) -> None: ...


class AutopilotPlant(Protocol):
    """What the emulator needs of kite_sim.plant.Plant."""
    def truth(self) -> Any: ...
    def set_pitch_setpoint(self, pitch_rad: float) -> None: ...
    def set_spoiler(self, fraction: float) -> None: ...
    def release_cable(self) -> None: ...


@dataclass
class EmulatorSettings:
    telemetry_rate_hz: float = 5.0     # MP2028 telemetry (thesis Table 8.4)
    heartbeat_rate_hz: float = 1.0
    # home: used only when the truth has no lat/lon/alt of its own (the plant's are preferred)
    home_lat_deg: float = -37.47       # Riddell Airfield, Victoria (thesis 10.4), approximate
    home_lon_deg: float = 144.68
    home_alt_m: float = 300.0          # approximate field elevation (not in the thesis)
    release_servo: int = 9             # autopilot servo output wired to the tether release
    spoiler_actuator: int = 1          # MAV_CMD_DO_SET_ACTUATOR index (1-6) of the spoiler
    spoiler_timeout_s: float = 3.0     # no spoiler command for this long: retract (the ground station is gone)
    glider_battery_v: float = 11.1     # the MP2028's own supply: not modelled, reported constant


@dataclass
class EmulatorCounters:
    sent: Dict[str, int] = field(default_factory=dict)
    received: Dict[str, int] = field(default_factory=dict)
    bad_data: int = 0          # undecodable bytes or bad CRCs
    not_for_us: int = 0        # addressed to another system or component
    refused_setpoints: int = 0  # SET_ATTITUDE_TARGET with an unusable quaternion or pitch
    dropped_link_loss: int = 0  # datagrams discarded while the link_loss fault is active
    transport_errors: int = 0   # socket errors on receive


def _xyz(v: Any) -> Tuple[float, float, float]:
    if hasattr(v, 'x'):
        return float(v.x), float(v.y), float(v.z)
    return float(v[0]), float(v[1]), float(v[2])


def pitch_from_quaternion(w: float, x: float, y: float, z: float) -> float:
    """Pitch (rad) of a body-to-NED quaternion [w, x, y, z], ZYX Euler convention."""
    s = 2.0 * (w * y - z * x)
    return math.asin(max(-1.0, min(1.0, s)))


def ned_to_geodetic(north_m: float, east_m: float, down_m: float,
                    home_lat_deg: float, home_lon_deg: float, home_alt_m: float) -> Tuple[float, float, float]:
    """NED offset from home -> (lat deg, lon deg, alt m above mean sea level), flat earth."""
    lat = home_lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
    lon = home_lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))))
    return lat, lon, home_alt_m - down_m


class MavlinkEmulator:
    def __init__(self, plant: AutopilotPlant, transport: Transport, clock: Callable[[], float],
                 settings: Optional[EmulatorSettings] = None):
        self.plant = plant
        self.settings = settings or EmulatorSettings()
        self.clock = clock
        self._boot_s = clock()
        self.transport = transport
        self.mav = mavlink.MAVLink(transport, srcSystem=SYSTEM_ID, srcComponent=COMPONENT_ID)
        self.mav.robust_parsing = True  # bad bytes come back as BAD_DATA, never an exception
        self.counters = EmulatorCounters()
        self.link_lost = False
        self.last_setpoint_rad: Optional[float] = None
        self.last_setpoint_s: Optional[float] = None
        self.released = False
        self.spoiler_s: Optional[float] = None     # when the last spoiler command came (None: retracted)
        self._periods: Dict[int, float] = {}
        self._due: Dict[int, float] = {}
        self._prev_pos: Optional[Tuple[float, Tuple[float, float, float]]] = None
        self.set_telemetry_rate(self.settings.telemetry_rate_hz)
        self._periods[mavlink.MAVLINK_MSG_ID_HEARTBEAT] = 1.0 / self.settings.heartbeat_rate_hz

    def set_telemetry_rate(self, rate_hz: float) -> None:
        for msg_id in TELEMETRY_IDS:
            self._periods[msg_id] = 1.0 / rate_hz
            self._due.pop(msg_id, None)

    def set_plant(self, plant: AutopilotPlant) -> None:
        """A new plant (scenario reset): forget what belonged to the old one."""
        self.plant = plant
        self.released = False
        self.last_setpoint_rad = self.last_setpoint_s = self.spoiler_s = None
        self._prev_pos = None

    def time_boot_ms(self, now: float) -> int:
        return int((now - self._boot_s) * 1000.0) & 0xFFFFFFFF

    # ---- the cycle -------------------------------------------------------------------------
    def poll(self, now: Optional[float] = None) -> None:
        """Read all pending input, then send every message that is due at `now` (s, clock time)."""
        now = self.clock() if now is None else now
        truth = self.plant.truth()
        self.link_lost = bool(getattr(truth, 'active_faults', 0) & FAULT_LINK_LOSS)
        self._read(now)
        if self.spoiler_s is not None and now - self.spoiler_s > self.settings.spoiler_timeout_s:
            self.plant.set_spoiler(0.0)
            self.spoiler_s = None
        if self.link_lost:
            self._due.clear()  # when the link returns, everything is sent at once, then on rate
            return
        for msg_id, period in self._periods.items():
            if period <= 0.0:
                continue
            due = self._due.get(msg_id)
            if due is None or now >= due - 1e-6:  # 1 us: float sums of periods must not slip a poll
                self._send(msg_id, now, truth)
                # next slot on the grid; after a stall, restart from now rather than burst
                self._due[msg_id] = now + period if due is None or now - due > period else due + period

    def _read(self, now: float) -> None:
        for _ in range(MAX_DATAGRAMS_PER_POLL):
            try:
                data = self.transport.recv()
            except OSError:  # a socket error the transport does not swallow: try again next poll
                self.counters.transport_errors += 1
                return
            if not data:
                return
            if self.link_lost:
                self.counters.dropped_link_loss += 1
                continue
            for msg in self.mav.parse_buffer(bytes(data)) or ():
                self._handle(msg, now)

    # ---- input -----------------------------------------------------------------------------
    def _handle(self, msg, now: float) -> None:
        kind = msg.get_type()
        if kind == 'BAD_DATA':
            self.counters.bad_data += 1
            return
        self.counters.received[kind] = self.counters.received.get(kind, 0) + 1
        if kind == 'SET_ATTITUDE_TARGET':
            if self._for_us(msg):
                self._on_attitude_target(msg, now)
        elif kind == 'COMMAND_LONG':
            if self._for_us(msg):
                self._on_command(msg, now)

    def _for_us(self, msg) -> bool:
        ok = msg.target_system in (0, SYSTEM_ID) and msg.target_component in (0, COMPONENT_ID)
        if not ok:
            self.counters.not_for_us += 1
        return ok

    def _on_attitude_target(self, msg, now: float) -> None:
        if msg.type_mask & mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE:
            return  # rates or thrust only: the MP2028 holds a pitch, nothing here for it
        w, x, y, z = (float(c) for c in msg.q)
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not math.isfinite(norm) or abs(norm - 1.0) > 0.05:
            self.counters.refused_setpoints += 1
            return
        pitch = pitch_from_quaternion(w / norm, x / norm, y / norm, z / norm)
        try:
            self.plant.set_pitch_setpoint(pitch)
        except ValueError:  # outside what the autopilot accepts (the plant says which range)
            self.counters.refused_setpoints += 1
            return
        self.last_setpoint_rad, self.last_setpoint_s = pitch, now

    def _on_command(self, msg, now: float) -> None:
        if msg.command == mavlink.MAV_CMD_DO_SET_SERVO:
            if int(round(msg.param1)) == self.settings.release_servo:
                self.plant.release_cable()  # idempotent: a retried command is accepted again
                self.released = True
                result = mavlink.MAV_RESULT_ACCEPTED
            else:
                result = mavlink.MAV_RESULT_DENIED
        elif msg.command == mavlink.MAV_CMD_DO_SET_ACTUATOR:
            result = self._set_spoiler(getattr(msg, f'param{self.settings.spoiler_actuator}'), now)
        elif msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(int(msg.param1), float(msg.param2))
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self._count_sent('COMMAND_ACK')
        self.mav.command_ack_send(msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())

    def _set_spoiler(self, value: float, now: float) -> int:
        if math.isnan(value):               # MAVLink: NaN = leave this actuator alone
            return mavlink.MAV_RESULT_ACCEPTED
        try:
            self.plant.set_spoiler(value)
        except ValueError:                  # outside 0-1 (the plant says so)
            return mavlink.MAV_RESULT_DENIED
        self.spoiler_s = now if value > 0.0 else None
        return mavlink.MAV_RESULT_ACCEPTED

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in self._periods:
            return mavlink.MAV_RESULT_DENIED
        if interval_us == 0:  # MAVLink: 0 = the default rate
            default = (self.settings.heartbeat_rate_hz if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT
                       else self.settings.telemetry_rate_hz)
            self._periods[msg_id] = 1.0 / default
        elif interval_us < 0:  # -1 = stop sending it
            self._periods[msg_id] = 0.0
        else:
            self._periods[msg_id] = max(interval_us * 1e-6, 0.01)  # at most 100 Hz
        self._due.pop(msg_id, None)
        return mavlink.MAV_RESULT_ACCEPTED

    # ---- output ----------------------------------------------------------------------------
    def _count_sent(self, kind: str) -> None:
        self.counters.sent[kind] = self.counters.sent.get(kind, 0) + 1

    def _velocity(self, truth, now: float, pos) -> Tuple[float, float, float]:
        for name in ('ground_velocity_mps', 'glider_velocity_mps'):
            v = getattr(truth, name, None)
            if v is not None:
                return _xyz(v)
        # no velocity in the truth: difference of successive positions
        prev, self._prev_pos = self._prev_pos, (now, pos)
        if prev is None or now <= prev[0]:
            return 0.0, 0.0, 0.0
        dt = now - prev[0]
        return tuple((a - b) / dt for a, b in zip(pos, prev[1], strict=True))

    def _geodetic(self, truth, pos) -> Tuple[float, float, float]:
        """The plant's own lat/lon/alt when it has them (one source of truth), else NED around home."""
        if all(hasattr(truth, n) for n in ('lat_deg', 'lon_deg', 'alt_m')):
            return float(truth.lat_deg), float(truth.lon_deg), float(truth.alt_m)
        s = self.settings
        return ned_to_geodetic(*pos, s.home_lat_deg, s.home_lon_deg, s.home_alt_m)

    def _send(self, msg_id: int, now: float, truth) -> None:
        t_ms = self.time_boot_ms(now)
        s = self.settings
        if msg_id == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            events = int(getattr(truth, 'events', 0))
            state = (mavlink.MAV_STATE_CRITICAL if events & EVENT_CRASH
                     else mavlink.MAV_STATE_STANDBY if events & EVENT_ON_GROUND else mavlink.MAV_STATE_ACTIVE)
            mode = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
                    | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
            self.mav.heartbeat_send(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, mode, 0, state)
            self._count_sent('HEARTBEAT')
        elif msg_id == mavlink.MAVLINK_MSG_ID_ATTITUDE:
            p, q, r = self._rates(truth)
            self.mav.attitude_send(t_ms, truth.roll_rad, truth.pitch_rad, truth.yaw_rad, p, q, r)
            self._count_sent('ATTITUDE')
        elif msg_id in (mavlink.MAVLINK_MSG_ID_VFR_HUD, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            pos = _xyz(truth.glider_position_m)
            vn, ve, vd = self._velocity(truth, now, pos)
            lat, lon, alt = self._geodetic(truth, pos)
            heading_deg = math.degrees(truth.yaw_rad) % 360.0
            if msg_id == mavlink.MAVLINK_MSG_ID_VFR_HUD:
                self.mav.vfr_hud_send(truth.airspeed_mps, math.hypot(vn, ve), int(round(heading_deg)) % 360, 0,
                                      alt, -vd)
                self._count_sent('VFR_HUD')
            else:
                self.mav.global_position_int_send(t_ms, int(round(lat * 1e7)), int(round(lon * 1e7)),
                                                  int(round(alt * 1000.0)), int(round(-pos[2] * 1000.0)),
                                                  _cm_s(vn), _cm_s(ve), _cm_s(vd),
                                                  int(round(heading_deg * 100.0)) % 36000)
                self._count_sent('GLOBAL_POSITION_INT')
        elif msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            self.mav.sys_status_send(SENSORS, SENSORS, SENSORS, 0, int(round(s.glider_battery_v * 1000.0)), -1, -1,
                                     0, self.counters.bad_data & 0xFFFF, 0, 0, 0, 0)
            self._count_sent('SYS_STATUS')

    @staticmethod
    def _rates(truth) -> Tuple[float, float, float]:
        for names in (('roll_rate_radps', 'pitch_rate_radps', 'yaw_rate_radps'), ('p_radps', 'q_radps', 'r_radps')):
            if all(hasattr(truth, n) for n in names):
                return tuple(float(getattr(truth, n)) for n in names)
        return 0.0, 0.0, 0.0


def _cm_s(v_mps: float) -> int:
    return max(-32768, min(32767, int(round(v_mps * 100.0))))
