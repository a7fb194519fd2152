"""Mechanical and electrical power of the winch and their cumulative energies (DESIGN.md section 3).

Sign convention: mechanical power T*v is + when the tether pays out (the glider works on the winch);
electrical power generated = -(V_applied * i_main) is + when the battery is charged (the main
current is negative while generating).

Only valid, physically bounded estimates count: a |T*v| beyond `mech_power_bound_w` is a fault of the
estimate (published not valid, counted in the estimator's `power_faults`), and the meters integrate
only between two counted samples.
"""
from __future__ import annotations

from typing import Optional, Tuple

from kite_common.params import ParamSpec

# DESIGN.md 4: 24 V x the Sabertooth's 50 A peak is 1.2 kW, ~1.6 kW at the shaft at top speed; 3 kW is beyond the winch
MECH_POWER_BOUND_W = 3000.0
POWER_BOUND_SPEC = ParamSpec('mech_power_bound_w', MECH_POWER_BOUND_W, '|T*v| beyond this is a fault of the '
                             'estimate: published not valid, not counted in the energies, W', 10.0, 1e7)


def mech_power_w(tension_n: float, cable_speed_mps: float) -> float:
    return tension_n * cable_speed_mps


def elec_power_generated_w(applied_voltage_v: float, main_current_a: float) -> float:
    return -(applied_voltage_v * main_current_a)


def power_in_bound(mech_w: float, bound_w: float) -> bool:
    """False for a mechanical power the winch cannot have (or NaN): the estimate is wrong, not the winch."""
    return abs(mech_w) <= bound_w


class EnergyMeter:
    """Trapezoidal integral of both powers over the sample times; repeated or older times add nothing, nor
    does an interval with a sample that does not count (not valid, or out of bound) at either end."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.mech_energy_j = 0.0
        self.elec_energy_generated_j = 0.0
        self._last: Optional[Tuple[float, float, float, bool]] = None

    def update(self, t_s: float, mech_w: float, elec_w: float, count: bool = True) -> Tuple[float, float]:
        if self._last is not None:
            t0, m0, e0, counted = self._last
            dt = t_s - t0
            if dt <= 0.0:
                return self.mech_energy_j, self.elec_energy_generated_j
            if counted and count:
                self.mech_energy_j += 0.5 * (m0 + mech_w) * dt
                self.elec_energy_generated_j += 0.5 * (e0 + elec_w) * dt
        self._last = (t_s, mech_w, elec_w, count)
        return self.mech_energy_j, self.elec_energy_generated_j


class BoundedEnergy:
    """The energy meters behind the validity gate: a valid estimate with a power out of bound becomes not
    valid (counted in power_faults), and only valid samples count."""

    def __init__(self, mech_power_bound_w: float = MECH_POWER_BOUND_W):
        self.bound_w = mech_power_bound_w
        self.meter = EnergyMeter()
        self.power_faults = 0

    def reset(self) -> None:
        self.meter.reset()
        self.power_faults = 0

    def update(self, t_s: float, mech_w: float, elec_w: float, valid: bool) -> Tuple[bool, float, float]:
        """(valid, mechanical energy J, electrical energy generated J) after this sample."""
        if valid and not power_in_bound(mech_w, self.bound_w):
            self.power_faults += 1
            valid = False
        return (valid, *self.meter.update(t_s, mech_w, elec_w, count=valid))
