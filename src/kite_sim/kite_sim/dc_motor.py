"""Permanent-magnet brushed DC motor (thesis eq 3.26-3.27, 8.3): quasi-static or with its inductance.

The plant (drives.py) calls the `*_at_emf` forms: it computes each drive's back emf once.

Sign convention (DESIGN.md section 3): voltage, current, torque and speed are + in the pay-out
direction, so a motor driven past its free speed has negative current (it generates).
"""
from __future__ import annotations

from kite_model.winch import MotorParams

QUASI_STATIC = 'quasi_static'
FULL = 'full'
MOTOR_MODELS = (QUASI_STATIC, FULL)


def current_at_emf(voltage_v: float, back_emf_v: float, resistance_ohm: float) -> float:
    """Quasi-static current for a back emf e = K_e w: i = (V - e) / R (eq 3.27 with L di/dt = 0)."""
    return (voltage_v - back_emf_v) / resistance_ohm


def current_rate_at_emf(voltage_v: float, current_a: float, back_emf_v: float, resistance_ohm: float,
                        inductance_h: float) -> float:
    """di/dt = (V - R i - e) / L for a back emf e = K_e w (eq 3.27)."""
    return (voltage_v - resistance_ohm * current_a - back_emf_v) / inductance_h


def quasi_static_current(m: MotorParams, voltage_v: float, speed_radps: float) -> float:
    """Current with L di/dt neglected: i = (V - K_e w) / R (eq 3.27 with di/dt = 0)."""
    return current_at_emf(voltage_v, m.k_e_vs_per_rad * speed_radps, m.resistance_ohm)


def steady_speed(m: MotorParams, voltage_v: float, current_a: float) -> float:
    """Steady speed at a voltage and current: w = (V - i R) / K_e (eq 8.3)."""
    return (voltage_v - current_a * m.resistance_ohm) / m.k_e_vs_per_rad


def free_speed_radps(m: MotorParams, voltage_v: float) -> float:
    """Unloaded speed at a voltage: w = V / K_e (eq 8.3 with i = 0)."""
    return voltage_v / m.k_e_vs_per_rad
