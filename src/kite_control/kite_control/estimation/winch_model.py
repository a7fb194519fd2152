"""The winch equations the estimators share (thesis 3.2, pay-out positive as DESIGN.md section 4)."""
from __future__ import annotations

import math

from kite_sim.winch_params import COUNTS_PER_REV, WinchParams

try:  # the driver's conversion is the one source of truth for counts -> metres
    from kite_winch_driver.conversions import cable_length_from_counts as _driver_length
except ImportError:  # driver area not built yet: same formula locally (eq 3.25)
    _driver_length = None


def motor_angle_rad(counts: int) -> float:
    return counts * (2.0 * math.pi / COUNTS_PER_REV)


def cable_length_m(counts: int, winch: WinchParams) -> float:
    """Cable paid out beyond the count-zero reference, m (eq 3.25: alpha = l * GR / CR)."""
    if _driver_length is not None:
        return _driver_length(counts, winch.gear_ratio, winch.capstan_radius_m, COUNTS_PER_REV)
    return motor_angle_rad(counts) / winch.k


def tension_from_motor(winch: WinchParams, omega_radps: float, omega_dot_radps2: float,
                       current_a: float) -> float:
    """T = k (J omega_dot - K_t i + b omega): eq 3.26 in the pay-out-positive convention."""
    m = winch.main
    return winch.k * (m.inertia_kgm2 * omega_dot_radps2 - m.k_t_nm_per_a * current_a
                      + m.friction_nms_per_rad * omega_radps)
