"""The winch driver's outgoing messages from the safety's readings and outputs: /winch/sensors,
/winch/joint_states, /winch/battery, and the values and level of its /diagnostics report.
"""
from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

from sensor_msgs.msg import BatteryState, JointState

from kite_common.diagnostics import ERROR, OK, WARN
from kite_interfaces.msg import WinchSensors
from kite_model.contract import FAULT_NOT_ARMED
from kite_model.phidgets import motor_angle_from_counts
from kite_winch_driver.safety import Outputs, Readings, Safety, fault_names


def sensors_msg(r: Readings, out: Outputs, faults: int, counts_per_rev: int, stamp,
                wire_pulses_us: Optional[Tuple[float, float]] = None, unverified: bool = False) -> WinchSensors:
    """wire_pulses_us: the pulses as written (mirrored for a reversed drive); default the outputs' own."""
    msg = WinchSensors()
    msg.header.stamp = stamp
    msg.header.frame_id = 'winch'
    msg.encoder_count = int(r.encoder_position)
    msg.encoder_event_time_s = float(r.encoder_event_time_s)
    msg.encoder_events = int(r.encoder_events) & 0xFFFFFFFF
    msg.motor_angle_rad = motor_angle_from_counts(r.encoder_position, counts_per_rev)
    msg.main_current_a = float(r.main_current_a)
    msg.storage_current_a = float(r.storage_current_a)
    msg.battery_voltage_v = float(r.battery_v)
    msg.main_sensor_ratio = float(r.main_ratio)
    msg.storage_sensor_ratio = float(r.storage_ratio)
    msg.battery_sensor_v = float(r.battery_sensor_v)
    msg.main_applied_voltage_v = float(out.main_applied_v)
    msg.storage_applied_voltage_v = float(out.storage_applied_v)
    main_us, storage_us = wire_pulses_us or (out.main_pulse_us, out.storage_pulse_us)
    msg.main_pulse_us = float(main_us)
    msg.storage_pulse_us = float(storage_us)
    msg.fault_flags = int(faults)
    msg.cable_length_unverified = bool(unverified)
    return msg


class JointStates:
    """The main motor's JointState; its speed from successive encoder events (a raw difference: the estimator
    filters)."""

    def __init__(self):
        self._prev: Optional[Tuple[int, float]] = None

    def msg(self, r: Readings, name: str, counts_per_rev: int, k_t_nm_per_a: float, stamp) -> JointState:
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = [name]
        msg.position = [motor_angle_from_counts(r.encoder_position, counts_per_rev)]
        msg.velocity = [self._speed(r, counts_per_rev)]
        msg.effort = [k_t_nm_per_a * r.main_current_a]   # eq 3.25: torque = K_t i
        return msg

    def _speed(self, r: Readings, counts_per_rev: int) -> float:
        prev, self._prev = self._prev, (r.encoder_position, r.encoder_event_time_s)
        if prev is None or r.encoder_event_time_s <= prev[1]:
            return 0.0
        return motor_angle_from_counts(r.encoder_position - prev[0],
                                       counts_per_rev) / (r.encoder_event_time_s - prev[1])


def battery_msg(v: float, battery_min_v: float, stamp) -> BatteryState:
    msg = BatteryState()
    msg.header.stamp = stamp
    msg.voltage = float(v)
    for field in ('temperature', 'current', 'charge', 'capacity', 'design_capacity', 'percentage'):
        setattr(msg, field, math.nan)     # not measured (the 1122s measure the motor currents)
    msg.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_UNKNOWN
    msg.power_supply_health = (BatteryState.POWER_SUPPLY_HEALTH_GOOD if math.isfinite(v) and v >= battery_min_v
                               else BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN if not math.isfinite(v)
                               else BatteryState.POWER_SUPPLY_HEALTH_DEAD)
    msg.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_VRLA   # sealed lead acid, 24 V
    msg.present = math.isfinite(v)
    msg.location = 'winch'
    return msg


def safety_report(s: Safety, values: Dict[str, object]) -> Tuple[int, str, Dict[str, object]]:
    """The /diagnostics level, message and values of an active safety (values: the node's own, extended)."""
    r, out = s.readings, s.outputs
    values.update(faults=','.join(fault_names(s.faults)) or 'none', fault_flags=s.faults,
                  main_pulse_us=f'{out.main_pulse_us:.1f}', storage_pulse_us=f'{out.storage_pulse_us:.1f}',
                  main_saturated=out.main_saturated, storage_saturated=out.storage_saturated,
                  battery_v=f'{r.battery_v:.2f}', main_current_a=f'{r.main_current_a:.2f}',
                  storage_current_a=f'{r.storage_current_a:.2f}', main_rms_current_a=f'{math.sqrt(r.heat_a2):.1f}',
                  storage_speed_radps=f'{r.storage_speed_radps:.0f}', encoder_events=r.encoder_events,
                  command_sequence_gaps=s.sequence_gaps, storage_overdrive=s.window.open,
                  current_clamp_frames=s.clamp.frames)
    if s.faults & ~FAULT_NOT_ARMED:
        return ERROR, s.cause, values
    if s.faults:
        return WARN, s.cause, values
    if out.main_saturated or out.storage_saturated:
        return WARN, 'voltage demand saturated at the pulse limits', values
    return OK, 'outputs following commands', values
