"""The ground winch: main motor through the gear and capstan, and the storage drum motor behind it
(thesis eq 3.23-3.27, 10.1; DESIGN.md section 4). Pay-out positive.

Main: motor speed w = k l_dot with k = GR / CR (eq 3.25); the capstan puts k K_t i on the cable and
k^2 b l_dot of friction; its inertia seen at the cable is J k^2. Tension to torque: tau = T CR / GR
(eq 10.1). Storage: the drum (radius r_d, pulley ratio n) winds the cable behind the capstan with
k_s = n / r_d; the cable is taken as tied to the drum too, so the storage motor adds k_s K_t,s i_s to
the cable force and J_s k_s^2 to the inertia. The drum radius is held at its empty value.
"""
from __future__ import annotations

from dataclasses import dataclass

from kite_model.winch import WinchParams


def tension_from_torque(torque_nm: float, gear_ratio: float, capstan_radius_m: float) -> float:
    """Cable tension held by a motor torque: T = tau GR / CR (eq 10.1)."""
    return torque_nm * gear_ratio / capstan_radius_m


def torque_from_tension(tension_n: float, gear_ratio: float, capstan_radius_m: float) -> float:
    return tension_n * capstan_radius_m / gear_ratio


@dataclass(frozen=True)
class WinchModel:
    """Flattened constants of the winch for the plant's hot loop."""
    params: WinchParams
    k: float          # main: rad of motor per m of cable
    ks: float         # storage: rad of motor per m of cable
    mass_kg: float    # J k^2 + J_s k_s^2: winch inertia seen at the cable
    damping: float    # k^2 b + k_s^2 b_s, N per m/s
    force_per_a: float
    storage_force_per_a: float

    has_storage: bool = True

    @classmethod
    def from_params(cls, p: WinchParams, storage: bool = True) -> 'WinchModel':
        """storage=False leaves the storage drum out, as the thesis's Chapter 6 simulations did."""
        k = p.k
        ks = p.storage_pulley_ratio / p.drum_radius_empty_m
        sto = 1.0 if storage else 0.0
        return cls(params=p, k=k, ks=ks,
                   mass_kg=p.main.inertia_kgm2 * k * k + sto * p.storage.inertia_kgm2 * ks * ks,
                   damping=p.main.friction_nms_per_rad * k * k + sto * p.storage.friction_nms_per_rad * ks * ks,
                   force_per_a=k * p.main.k_t_nm_per_a, storage_force_per_a=sto * ks * p.storage.k_t_nm_per_a,
                   has_storage=storage)

    def cable_force(self, main_current_a: float, storage_current_a: float, speed_mps: float,
                    storage_coupled: bool = True) -> float:
        """Force of the winch on the cable, N, + pay-out (eq 3.26 without the inertia term)."""
        if storage_coupled:
            return (self.force_per_a * main_current_a + self.storage_force_per_a * storage_current_a
                    - self.damping * speed_mps)
        p = self.params
        return self.force_per_a * main_current_a - p.main.friction_nms_per_rad * self.k * self.k * speed_mps

    def stored_energy_j(self, speed_mps: float, main_current_a: float = 0.0, storage_current_a: float = 0.0,
                        with_inductance: bool = False) -> float:
        """Kinetic energy of the rotating parts (+ magnetic energy of the windings if modelled)."""
        e = 0.5 * self.mass_kg * speed_mps * speed_mps
        if with_inductance:
            p = self.params
            e += 0.5 * (p.main.inductance_h * main_current_a ** 2 + p.storage.inductance_h * storage_current_a ** 2)
        return e
