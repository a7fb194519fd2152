"""Reel-in: PI loops hold a low main-drive current (thesis 10.3.3, Figure 6.3 and 6.45)."""
from __future__ import annotations

from kite_control.control.pi import PI


class RetrieveCurrentLoop:
    """Main drive current held at current_set_a (negative: torque in the reel-in direction).

    The thesis ran a pure PI in continuous time (kp 1, raised to 10 at 25 m/s: Figure 6.45). Our
    loop is sampled at the control rate behind a one-frame actuation delay, where a pure PI with
    the motor's 1/R = 5.6 A/V gain would oscillate; so the steady-state law of Figure 10.8
    (V = K_e*omega + R*I_set) is the feedforward and the PI trims what the model gets wrong.
    The integrator is reset on every mode change (10.3.3).
    """

    def __init__(self, kp_v_per_a: float, ki_v_per_as: float, v_max: float):
        self.pi = PI(kp_v_per_a, ki_v_per_as, -v_max, v_max)

    def reset(self) -> None:
        self.pi.reset()

    def update(self, current_set_a: float, current_a: float, motor_speed_radps: float,
               resistance_ohm: float, k_e_vs_per_rad: float, dt_s: float) -> float:
        feedforward = k_e_vs_per_rad * motor_speed_radps + resistance_ohm * current_set_a
        return self.pi.update(current_set_a - current_a, dt_s, feedforward)
