"""Permanent-magnet brushed DC motor (thesis eq 3.26-3.27, 8.3): quasi-static or with its inductance.

Sign convention (DESIGN.md section 3): voltage, current, torque and speed are + in the pay-out
direction, so a motor driven past its free speed has negative current (it generates).
"""
from __future__ import annotations

import math

from kite_model.winch import MotorParams

QUASI_STATIC = 'quasi_static'
FULL = 'full'
MOTOR_MODELS = (QUASI_STATIC, FULL)


def quasi_static_current(m: MotorParams, voltage_v: float, speed_radps: float) -> float:
    """Current with L di/dt neglected: i = (V - K_e w) / R (eq 3.27 with di/dt = 0)."""
    return (voltage_v - m.k_e_vs_per_rad * speed_radps) / m.resistance_ohm


def current_rate(m: MotorParams, voltage_v: float, current_a: float, speed_radps: float) -> float:
    """di/dt = (V - R i - K_e w) / L (eq 3.27)."""
    return (voltage_v - m.resistance_ohm * current_a - m.k_e_vs_per_rad * speed_radps) / m.inductance_h


def torque(m: MotorParams, current_a: float) -> float:
    """Electromagnetic torque K_t i, N*m (eq 3.26)."""
    return m.k_t_nm_per_a * current_a


def steady_speed(m: MotorParams, voltage_v: float, current_a: float) -> float:
    """Steady speed at a voltage and current: w = (V - i R) / K_e (eq 8.3)."""
    return (voltage_v - current_a * m.resistance_ohm) / m.k_e_vs_per_rad


def voltage_for_current(m: MotorParams, current_a: float, speed_radps: float) -> float:
    """Voltage that holds a current at a speed (Figure 10.8's steady-state law): V = K_e w + i R."""
    return m.k_e_vs_per_rad * speed_radps + current_a * m.resistance_ohm


def electrical_time_constant_s(m: MotorParams) -> float:
    return m.inductance_h / m.resistance_ohm


def free_speed_radps(m: MotorParams, voltage_v: float) -> float:
    return voltage_v / m.k_e_vs_per_rad


def rpm(speed_radps: float) -> float:
    return speed_radps * 60.0 / (2.0 * math.pi)
