"""The `winch.*` parameter block: the main drive's constants as the driver, the estimator and the controller
all declare them (the same names, set once per profile in its `winch:` section), and the WinchParams they
stand for. Field metadata follows kite_common.params.setting (description, min, max)."""
from __future__ import annotations

from dataclasses import dataclass, field, replace

from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import THESIS_WINCH, WinchParams


def _f(default, description: str, lo=None, hi=None):
    return field(default=default, metadata={'description': description, 'min': lo, 'max': hi})


_M = THESIS_WINCH.main


@dataclass(frozen=True)
class WinchSettings:
    gear_ratio: float = _f(THESIS_WINCH.gear_ratio, 'main drive gear ratio GR, motor revs per capstan rev '
                           '(chain 48/14, belt 60/18, 2:1)', 0.5, 20.0)
    capstan_radius_m: float = _f(THESIS_WINCH.capstan_radius_m, 'capstan radius CR, m', 0.005, 0.2)
    resistance_ohm: float = _f(_M.resistance_ohm, 'main motor armature resistance R, ohm', 0.01, 5.0)
    k_e_vs_per_rad: float = _f(_M.k_e_vs_per_rad, 'main motor back-emf constant K_e, V*s/rad', 0.001, 1.0)
    k_t_nm_per_a: float = _f(_M.k_t_nm_per_a, 'main motor torque constant K_t, N*m/A', 0.001, 1.0)
    inertia_kgm2: float = _f(_M.inertia_kgm2, 'main motor and capstan inertia J, kg*m^2', 1e-6, 1.0)
    friction_nms_per_rad: float = _f(_M.friction_nms_per_rad, 'main motor viscous friction b, N*m*s/rad', 0.0, 1.0)
    counts_per_rev: int = _f(COUNTS_PER_REV, 'encoder counts per main motor revolution', 1, 1000000)

    @property
    def winch_ratio_per_m(self) -> float:
        """k = GR / CR, rad of motor per m of cable (eq 3.23)."""
        return self.gear_ratio / self.capstan_radius_m

    @property
    def tension_per_amp_n_per_a(self) -> float:
        """k K_t, the cable tension one ampere of main current holds at steady speed (eq 3.24), N/A."""
        return self.winch_ratio_per_m * self.k_t_nm_per_a

    def params(self, base: WinchParams = THESIS_WINCH) -> WinchParams:
        """The WinchParams these settings give (the storage drive and the cable as base's)."""
        main = replace(base.main, resistance_ohm=self.resistance_ohm, k_e_vs_per_rad=self.k_e_vs_per_rad,
                       k_t_nm_per_a=self.k_t_nm_per_a, inertia_kgm2=self.inertia_kgm2,
                       friction_nms_per_rad=self.friction_nms_per_rad)
        return replace(base, main=main, gear_ratio=self.gear_ratio, capstan_radius_m=self.capstan_radius_m)

    @classmethod
    def from_params(cls, wp: WinchParams, counts_per_rev: int = COUNTS_PER_REV) -> 'WinchSettings':
        m = wp.main
        return cls(gear_ratio=wp.gear_ratio, capstan_radius_m=wp.capstan_radius_m, resistance_ohm=m.resistance_ohm,
                   k_e_vs_per_rad=m.k_e_vs_per_rad, k_t_nm_per_a=m.k_t_nm_per_a, inertia_kgm2=m.inertia_kgm2,
                   friction_nms_per_rad=m.friction_nms_per_rad, counts_per_rev=counts_per_rev)
