"""The winch equations the estimators share (thesis 3.2, pay-out positive as DESIGN.md section 4).

Everything is referred to the main motor shaft (omega = k l_dot, eq 3.25). With the storage drum
coupled to the cable (the simulator's model, and a real capstan: the storage side holds the cable taut
behind it), the storage motor adds its torque and its inertia and friction through k_s / k, where
k_s = pulley ratio / drum radius is its rad per m of cable.
"""
from __future__ import annotations

from dataclasses import dataclass

# the driver's conversions are the one source of truth for counts -> angle and metres
from kite_model.phidgets import COUNTS_PER_REV, cable_length_from_counts
from kite_model.phidgets import motor_angle_from_counts as motor_angle_rad  # noqa: F401 (re-export)
from kite_model.winch import WinchParams


def cable_length_m(counts: int, winch: WinchParams) -> float:
    """Cable paid out beyond the count-zero reference, m (eq 3.25: alpha = l * GR / CR)."""
    return cable_length_from_counts(counts, winch.gear_ratio, winch.capstan_radius_m, COUNTS_PER_REV)


@dataclass(frozen=True)
class ShaftModel:
    """J omega_dot = K_t i + K_st i_s + T/k - b omega at the main motor shaft (eq 3.23 with eq 3.26's load)."""
    k: float           # rad of motor per m of cable
    inertia: float     # J (+ J_s (k_s/k)^2), kg m^2
    friction: float    # b (+ b_s (k_s/k)^2), N m s
    k_t: float         # main torque constant, N m / A
    k_st: float        # storage torque at the main shaft per A of storage current, N m / A (0: uncoupled)
    k_e: float         # main back-emf constant, V s / rad
    resistance: float  # main armature resistance, ohm

    @classmethod
    def from_winch(cls, winch: WinchParams, storage_coupled: bool = True) -> 'ShaftModel':
        m, s, k = winch.main, winch.storage, winch.k
        ratio = (winch.storage_pulley_ratio / winch.drum_radius_empty_m) / k if storage_coupled else 0.0
        return cls(k=k, inertia=m.inertia_kgm2 + s.inertia_kgm2 * ratio * ratio,
                   friction=m.friction_nms_per_rad + s.friction_nms_per_rad * ratio * ratio,
                   k_t=m.k_t_nm_per_a, k_st=s.k_t_nm_per_a * ratio, k_e=m.k_e_vs_per_rad,
                   resistance=m.resistance_ohm)

    def drive_torque(self, main_a: float, storage_a: float) -> float:
        return self.k_t * main_a + self.k_st * storage_a

    def tension(self, omega_radps: float, omega_dot_radps2: float, main_a: float, storage_a: float = 0.0) -> float:
        """T = k (J omega_dot - K_t i + b omega) (eq 3.26, pay-out positive), less the storage motor's pull."""
        return self.k * (self.inertia * omega_dot_radps2 - self.drive_torque(main_a, storage_a)
                         + self.friction * omega_radps)
