"""24 V sealed lead-acid battery with internal resistance (thesis Figure 10.32: ~20 % sag at launch).

Terminal voltage V_b = E - R_b * i_b with i_b the discharge current (+ discharging, - charging by
regeneration). R_b is chosen so a launch draw of ~35 A (main at its 29 A peak plus the overdriven
storage drive) sags a 25.4 V battery by ~20 % to ~20.3 V: R_b = 0.145 ohm (assumed; the thesis gives
the sag, not the resistance).
"""
from __future__ import annotations

from dataclasses import dataclass

DEFAULT_OCV_V = 25.4             # two charged 12 V SLA batteries in series (~12.7 V each)
DEFAULT_RESISTANCE_OHM = 0.145   # ~20 % sag at ~35 A (Figure 10.32)


@dataclass(frozen=True)
class BatteryParams:
    ocv_v: float = DEFAULT_OCV_V
    resistance_ohm: float = DEFAULT_RESISTANCE_OHM
    min_v: float = 1.0           # floor so a deep sag cannot make the terminal voltage negative


def terminal_voltage(b: BatteryParams, discharge_current_a: float, sag_v: float = 0.0) -> float:
    """V_b = (E - sag) - R_b i_b, floored at min_v."""
    v = b.ocv_v - sag_v - b.resistance_ohm * discharge_current_a
    return v if v > b.min_v else b.min_v


def terminal_voltage_quasi_static(b: BatteryParams, sag_v: float, dm: float, em: float, rm: float, ds: float,
                                  es: float, rs: float) -> float:
    """V_b = (E - sag) - R_b (dm i_m + ds i_s) with the quasi-static currents i = (d V_b - e) / R of the main
    and storage drives (duty d, back emf e, resistance R): linear in V_b. Not floored."""
    e, rb = b.ocv_v - sag_v, b.resistance_ohm
    return (e + rb * (dm * em / rm + ds * es / rs)) / (1.0 + rb * (dm * dm / rm + ds * ds / rs))


def terminal_voltage_for_power(b: BatteryParams, power_w: float, sag_v: float = 0.0) -> float:
    """Terminal voltage when the load draws power P (ideal PWM converters): V_b^2 - E V_b + R_b P = 0."""
    e = b.ocv_v - sag_v
    disc = e * e - 4.0 * b.resistance_ohm * power_w
    if disc <= 0.0:  # the battery cannot deliver that power: it collapses to its maximum-power point
        return max(e / 2.0, b.min_v)
    return max((e + disc ** 0.5) / 2.0, b.min_v)
