"""A discrete PI loop with output clamping and anti-windup, whose integrator can be reset."""
from __future__ import annotations


class PI:
    """u = kp*e + ki*integral(e); the integrator stops growing while the output is clamped."""

    def __init__(self, kp: float, ki: float, out_min: float = float('-inf'), out_max: float = float('inf')):
        self.kp, self.ki = kp, ki
        self.out_min, self.out_max = out_min, out_max
        self.integral = 0.0

    def reset(self, integral: float = 0.0) -> None:
        """Thesis 10.3.3: integrators reset on every mode change, so no wind-up carries over."""
        self.integral = integral

    def update(self, error: float, dt_s: float, feedforward: float = 0.0) -> float:
        candidate = self.integral + self.ki * error * dt_s
        u = feedforward + self.kp * error + candidate
        if u > self.out_max:
            u = self.out_max
            if error < 0:          # conditional integration: only unwind when saturated high
                self.integral = candidate
        elif u < self.out_min:
            u = self.out_min
            if error > 0:
                self.integral = candidate
        else:
            self.integral = candidate
        return u
