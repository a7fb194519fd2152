"""Reel-out: the main drive's steady-state current law (Figure 10.8) and the storage current PI."""
from __future__ import annotations

from kite_control.control.pi import PI


def deploy_voltage(motor_speed_radps: float, current_set_a: float, resistance_ohm: float,
                   k_e_vs_per_rad: float, clamp_at_zero: bool = True) -> float:
    """Figure 10.8 `Vset = fcn(ThD, CSet, R, Ke)`, in the pay-out-positive convention.

    The steady motor equation V = K_e*omega + R*i sets the voltage that makes the current
    current_set_a (negative while generating). When the back emf is too small for that
    (K_e*omega <= -I_set*R) the voltage is clamped at zero: the regenerative driver then
    passes whatever current the back emf drives into the battery. clamp_at_zero=False keeps the
    steady equation below 0 V, so the drive holds a slow drum with the set current.
    """
    back_emf = k_e_vs_per_rad * motor_speed_radps
    if back_emf > -current_set_a * resistance_ohm or not clamp_at_zero:
        return back_emf + current_set_a * resistance_ohm
    return 0.0


class StorageCurrentLoop:
    """10.3.2: a PI keeps the storage drum current at its set value (4 A in the field) so the
    cable between capstan and drum stays taut. The drum has no speed sensor: no feedforward."""

    def __init__(self, kp_v_per_a: float, ki_v_per_as: float, v_max: float):
        self.pi = PI(kp_v_per_a, ki_v_per_as, -v_max, v_max)

    def reset(self) -> None:
        self.pi.reset()

    def update(self, current_set_a: float, current_a: float, dt_s: float) -> float:
        return self.pi.update(current_set_a - current_a, dt_s)
