"""The winch's physical parameters, with their thesis sources: one place for every package (the driver,
estimator and controller read them as the `winch.*` parameters, kite_model.winch_params).

Main drive (thesis Table 5.2, 6.3, Chapter 9). The thesis swaps K_e and K_t between Table 5.2
(K_e 0.0443) and eq 9.4-9.5 (0.0491); we take K_e = K_t = 0.0491 (SI: V*s/rad == N*m/A), the value
of eq 8.3's check (532 rad/s at 24 V, -12 A).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

# Gear ratio presets GR (motor revs per capstan rev): chain 48/14, belt 60/18, second field day 2:1.
GEAR_PRESETS = {'chain': 48.0 / 14.0, 'belt': 60.0 / 18.0, 'direct2': 2.0}


@dataclass(frozen=True)
class MotorParams:
    resistance_ohm: float
    k_e_vs_per_rad: float        # back-emf constant, V*s/rad
    k_t_nm_per_a: float          # torque constant, N*m/A
    friction_nms_per_rad: float  # viscous friction b, N*m*s/rad
    inertia_kgm2: float          # rotor + what turns with it, kg*m^2
    inductance_h: float
    v_max_v: float
    i_peak_a: float
    i_cont_a: float


@dataclass(frozen=True)
class WinchParams:
    main: MotorParams
    storage: MotorParams
    gear_ratio: float            # GR, motor revs per capstan rev
    capstan_radius_m: float      # CR
    storage_pulley_ratio: float  # drum pulley / motor pulley (166 / 17.6)
    drum_radius_empty_m: float
    cable_mass_kg_per_m: float

    @property
    def k(self) -> float:
        """Winch ratio k = GR / CR, rad of motor per m of cable (eq 3.23: omega = k * l_dot)."""
        return self.gear_ratio / self.capstan_radius_m

    def with_gear(self, gear_ratio: float) -> 'WinchParams':
        return replace(self, gear_ratio=gear_ratio)


MAIN_MOTOR = MotorParams(
    resistance_ohm=0.177,          # Table 5.2 / eq 8.3
    k_e_vs_per_rad=0.0491,         # eq 9.4
    k_t_nm_per_a=0.0491,           # eq 9.5 (see module note)
    friction_nms_per_rad=0.00027,  # Table 5.2
    inertia_kgm2=670e-6,           # 640e-6 rotor + 30e-6 rest (Table 5.2)
    inductance_h=347e-6,           # Table 5.2: L/R ~ 2 ms
    v_max_v=24.0,
    i_peak_a=29.0,
    i_cont_a=12.5,
)

# Storage drive: 12 V motor (DESIGN.md section 4). Free speed 11,800 rpm at 12 V gives K_e ~ 0.0094.
STORAGE_MOTOR = MotorParams(
    resistance_ohm=0.4615,
    k_e_vs_per_rad=0.0094,
    k_t_nm_per_a=0.0094,
    friction_nms_per_rad=1e-6,
    inertia_kgm2=5e-6,             # not in the thesis: a small can motor with its pulley (assumed)
    inductance_h=100e-6,           # not in the thesis (assumed)
    v_max_v=12.0,
    i_peak_a=10.0,
    i_cont_a=4.0,
)

THESIS_WINCH = WinchParams(
    main=MAIN_MOTOR,
    storage=STORAGE_MOTOR,
    gear_ratio=GEAR_PRESETS['chain'],
    capstan_radius_m=0.021,        # 8.7 (0.022 in eq 10.1)
    storage_pulley_ratio=166.0 / 17.6,
    drum_radius_empty_m=0.025,
    cable_mass_kg_per_m=0.003,     # 2 mm tether (eq 3.29)
)
