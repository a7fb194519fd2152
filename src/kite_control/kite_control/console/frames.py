"""ROS messages -> JSON-ready dicts for the page (plain Python: reads message attributes only).

Values stay SI (the page converts rad to degrees for display); NaN and infinities become None
because JSON has no spelling for them and the browser's JSON.parse would reject the frame.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List

from kite_model import contract as C
from kite_model.contract import MODE_NAMES

PHASE_NAMES = {C.PHASE_NONE: '', C.PHASE_REEL_OUT: 'REEL-OUT', C.PHASE_REEL_IN: 'REEL-IN'}
# ControllerStatus LIMIT_* bits, as the operator reads them.
LIMIT_TEXT = {
    C.LIMIT_CABLE_MIN: 'cable at minimum length', C.LIMIT_CABLE_MAX: 'cable at maximum length',
    C.LIMIT_CURRENT_PEAK: 'main current at peak limit', C.LIMIT_CURRENT_CONT: 'main current at continuous limit',
    C.LIMIT_TENSION_LOW: 'tension low', C.LIMIT_VOLTAGE: 'voltage demand clipped',
    C.LIMIT_STALE_ESTIMATE: 'winch state stale', C.LIMIT_LINK_LOST: 'autopilot link lost',
    C.LIMIT_DRIVER_FAULT: 'driver fault', C.LIMIT_CABLE_BREAK: 'cable break', C.LIMIT_STALL: 'glider stall',
    C.LIMIT_TENSION_HIGH: 'current capped at the 150 N tension limit',
    C.LIMIT_AIRSPEED_LOW: 'airspeed near the stall: pitch lowered, reel-out braked',
    C.LIMIT_ENVELOPE: 'reel-out pitch trimmed to hold tension and speed in bounds',
    C.LIMIT_OVERHEAD: 'glider past the winch: AUTO ended the reel-in early',
}
LEVEL_NAMES = {0: 'ok', 1: 'warn', 2: 'error', 3: 'stale'}


def num(v) -> Any:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def stamp_s(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def winch_frame(m) -> Dict[str, Any]:
    """kite_interfaces/WinchState."""
    return {
        'stamp': stamp_s(m.header), 'estimator': m.estimator, 'valid': bool(m.valid),
        'cable_length_m': num(m.cable_length_m), 'cable_speed_mps': num(m.cable_speed_mps),
        'cable_accel_mps2': num(m.cable_accel_mps2), 'motor_speed_radps': num(m.motor_speed_radps),
        'tension_n': num(m.tension_n), 'main_current_a': num(m.main_current_a),
        'storage_current_a': num(m.storage_current_a), 'battery_voltage_v': num(m.battery_voltage_v),
        'main_voltage_v': num(m.main_applied_voltage_v), 'storage_voltage_v': num(m.storage_applied_voltage_v),
        'mech_power_w': num(m.mech_power_w), 'elec_power_w': num(m.elec_power_generated_w),
        'mech_energy_j': num(m.mech_energy_j), 'elec_energy_j': num(m.elec_energy_generated_j),
    }


def glider_frame(m) -> Dict[str, Any]:
    """kite_interfaces/GliderState."""
    return {
        'stamp': stamp_s(m.header), 'link_ok': bool(m.link_ok),
        'roll_rad': num(m.roll_rad), 'pitch_rad': num(m.pitch_rad), 'yaw_rad': num(m.yaw_rad),
        'pitch_setpoint_rad': num(m.pitch_setpoint_rad), 'airspeed_mps': num(m.airspeed_mps),
        'altitude_m': num(m.relative_altitude_m), 'altitude_msl_m': num(m.altitude_m),
        'groundspeed_mps': num(m.groundspeed_mps), 'climb_rate_mps': num(m.climb_rate_mps),
        'heading_deg': num(m.heading_deg), 'battery_voltage_v': num(m.battery_voltage_v),
    }


def cycle_frame(c) -> Dict[str, Any]:
    """kite_interfaces/CycleStats."""
    return {
        'index': int(c.index), 'start_time_s': num(c.start_time_s), 'duration_s': num(c.duration_s),
        'mech_energy_j': num(c.mech_energy_j), 'elec_energy_j': num(c.elec_energy_generated_j),
        'mean_mech_power_w': num(c.mean_mech_power_w), 'mean_elec_power_w': num(c.mean_elec_power_w),
        'efficiency': num(c.efficiency), 'cable_min_m': num(c.cable_min_m), 'cable_max_m': num(c.cable_max_m),
    }


def limit_names(flags: int) -> List[str]:
    return C.flag_names(flags, LIMIT_TEXT)


def controller_frame(m) -> Dict[str, Any]:
    """kite_interfaces/ControllerStatus."""
    cycles = [cycle_frame(c) for c in m.cycles if c.index > 0]
    if not cycles and m.last_cycle.index > 0:
        cycles = [cycle_frame(m.last_cycle)]
    return {
        'stamp': stamp_s(m.header), 'mode': int(m.mode),
        'mode_name': m.mode_name or MODE_NAMES.get(int(m.mode), str(m.mode)),
        'phase': PHASE_NAMES.get(int(m.phase), ''), 'time_in_mode_s': num(m.time_in_mode_s),
        'pitch_setpoint_rad': num(m.pitch_setpoint_rad), 'main_voltage_cmd_v': num(m.main_voltage_cmd_v),
        'storage_voltage_cmd_v': num(m.storage_voltage_cmd_v), 'cycle_count': int(m.cycle_count),
        'cycles': cycles, 'limit_flags': int(m.limit_flags), 'limits': limit_names(int(m.limit_flags)),
        'reason': m.last_transition_reason,
    }


def link_frame(m) -> Dict[str, Any]:
    """kite_interfaces/LinkStatus."""
    return {
        'connected': bool(m.connected), 'heartbeat_age_s': num(m.last_heartbeat_age_s),
        'messages': int(m.messages_received), 'bad_crc': int(m.bad_crc), 'bad_frames': int(m.bad_frames),
        'unknown_ids': int(m.unknown_ids), 'url': m.fcu_url,
    }


def diagnostic_entries(array) -> List[Dict[str, Any]]:
    """diagnostic_msgs/DiagnosticArray -> one dict per status, named by node (leading '/' dropped)."""
    out = []
    for s in array.status:
        level = s.level if isinstance(s.level, int) else int.from_bytes(s.level, 'little')
        out.append({'name': s.name.lstrip('/'), 'level': LEVEL_NAMES.get(level, 'error'), 'message': s.message,
                    'values': {kv.key: kv.value for kv in s.values}})
    return out
