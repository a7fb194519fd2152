"""The Phidgets' formulas (thesis 8.7, Appendix 1; the data sheets) both ways: what the driver converts
from and what the simulator's sensor models produce.

HighSpeed Encoder 1047 on the main motor shaft: a 1024-cycle quadrature disc, 4096 counts per revolution,
position-change events at most every 8 ms. 1122 30 A current sensor (DC): A = ratio / 0.0132 - 37.8787.
1135 precision voltage sensor: V = (volts - 2.5) / 0.0681. Signs as DESIGN.md section 3 (+ pay-out).
"""
from __future__ import annotations

import math

COUNTS_PER_REV = 4096             # 1024-cycle quadrature encoder on the main motor shaft (thesis 8.7)
ENCODER_INTERVAL_S = 0.008        # 1047: position-change events no closer than 8 ms (125 Hz)
RATIO_PER_A, RATIO_OFFSET_A = 0.0132, 37.8787   # 1122 DC
VOLT_PER_V, VOLT_OFFSET_V = 0.0681, 2.5         # 1135
TWO_PI = 2.0 * math.pi


def current_from_1122_ratio(ratio: float) -> float:
    """Current through a 1122 sensor (DC), A: A = ratio / 0.0132 - 37.8787."""
    return ratio / RATIO_PER_A - RATIO_OFFSET_A


def ratio_from_1122_current(current_a: float) -> float:
    """The 1122's voltage ratio for a current (noise-free, unquantised): the inverse."""
    return (current_a + RATIO_OFFSET_A) * RATIO_PER_A


def voltage_from_1135(sensor_v: float) -> float:
    """Voltage across a 1135 sensor, V: V = (volts - 2.5) / 0.0681."""
    return (sensor_v - VOLT_OFFSET_V) / VOLT_PER_V


def sensor_v_from_1135_voltage(voltage_v: float) -> float:
    """The 1135's output volts for a voltage (noise-free, unquantised): the inverse."""
    return voltage_v * VOLT_PER_V + VOLT_OFFSET_V


def motor_angle_from_counts(counts: int, counts_per_rev: int = COUNTS_PER_REV) -> float:
    """Main motor shaft angle, rad, + pay-out."""
    return TWO_PI * counts / counts_per_rev


def counts_from_motor_angle(angle_rad: float, counts_per_rev: int = COUNTS_PER_REV) -> int:
    """The encoder's count at a shaft angle (the inverse, floored as a quadrature count is)."""
    return math.floor(angle_rad / TWO_PI * counts_per_rev)


def cable_length_from_counts(counts: int, gear_ratio: float, capstan_radius_m: float,
                             counts_per_rev: int = COUNTS_PER_REV) -> float:
    """Cable paid out since count 0, m: l = theta_motor / k with k = GR / CR (eq 3.23)."""
    if gear_ratio <= 0 or capstan_radius_m <= 0 or counts_per_rev <= 0:
        raise ValueError(f'gear_ratio ({gear_ratio}), capstan_radius_m ({capstan_radius_m}) and '
                         f'counts_per_rev ({counts_per_rev}) must be positive')
    return motor_angle_from_counts(counts, counts_per_rev) * capstan_radius_m / gear_ratio
