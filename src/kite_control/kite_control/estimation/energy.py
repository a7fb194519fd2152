"""Mechanical and electrical power of the winch and their cumulative energies (DESIGN.md section 3).

Sign convention: mechanical power T*v is + when the tether pays out (the glider works on the winch);
electrical power generated = -(V_applied * i_main) is + when the battery is charged (the main
current is negative while generating).
"""
from __future__ import annotations

from typing import Optional, Tuple


def mech_power_w(tension_n: float, cable_speed_mps: float) -> float:
    return tension_n * cable_speed_mps


def elec_power_generated_w(applied_voltage_v: float, main_current_a: float) -> float:
    return -(applied_voltage_v * main_current_a)


class EnergyMeter:
    """Trapezoidal integral of both powers over the sample times; repeated or older times add nothing."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.mech_energy_j = 0.0
        self.elec_energy_generated_j = 0.0
        self._last: Optional[Tuple[float, float, float]] = None

    def update(self, t_s: float, mech_w: float, elec_w: float) -> Tuple[float, float]:
        if self._last is not None:
            t0, m0, e0 = self._last
            dt = t_s - t0
            if dt <= 0.0:
                return self.mech_energy_j, self.elec_energy_generated_j
            self.mech_energy_j += 0.5 * (m0 + mech_w) * dt
            self.elec_energy_generated_j += 0.5 * (e0 + elec_w) * dt
        self._last = (t_s, mech_w, elec_w)
        return self.mech_energy_j, self.elec_energy_generated_j
