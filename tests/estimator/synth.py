"""A small winch of our own for the estimator tests: the model of eq 3.23/3.26 with sensors like the Phidgets'.

Not the simulator (kite_sim): a deterministic stand-in with a known tension and voltage profile, so the
tests know the truth exactly and do not depend on another area.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, List

import numpy as np

from kite_control.estimation.base import SensorSample
from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import THESIS_WINCH, WinchParams


@dataclass
class Run:
    samples: List[SensorSample]
    t: np.ndarray
    speed_mps: np.ndarray
    tension_n: np.ndarray
    length_m: np.ndarray


def simulate(duration_s: float, voltage: Callable[[float], float], tension: Callable[[float], float],
             winch: WinchParams = THESIS_WINCH, current_noise_a: float = 0.3, seed: int = 1,
             event_period_s: float = 0.008, dt_s: float = 0.0005, omega0: float = 0.0) -> Run:
    """Integrate J w' = K_t i + T/k - b w, L i' = V - R i - K_e w; one sample per encoder event."""
    m, k = winch.main, winch.k
    rng = np.random.default_rng(seed)
    theta, omega = 0.0, omega0
    i = (voltage(0.0) - m.k_e_vs_per_rad * omega) / m.resistance_ohm
    t, next_event, last_count = 0.0, event_period_s, 0
    samples, ts, vs, tens, ls = [], [], [], [], []
    while t < duration_s:
        v, tn = voltage(t), tension(t)
        di = (v - m.resistance_ohm * i - m.k_e_vs_per_rad * omega) / m.inductance_h
        dw = (m.k_t_nm_per_a * i + tn / k - m.friction_nms_per_rad * omega) / m.inertia_kgm2
        # semi-implicit in the stiff current
        i = (i + dt_s * (v - m.k_e_vs_per_rad * omega) / m.inductance_h) / (1 + dt_s * m.resistance_ohm
                                                                             / m.inductance_h)
        del di
        omega += dt_s * dw
        theta += dt_s * omega
        t += dt_s
        if t >= next_event - 1e-12:
            next_event += event_period_s
            count = math.floor(theta / (2 * math.pi) * COUNTS_PER_REV)
            if count == last_count:
                continue  # the Phidget only reports a change of position
            last_count = count
            samples.append(SensorSample(
                t_s=t, encoder_count=count, encoder_event_time_s=t,
                main_current_a=i + float(rng.normal(0.0, current_noise_a)) if current_noise_a else i,
                storage_current_a=0.0, battery_voltage_v=24.0, main_applied_voltage_v=v,
                storage_applied_voltage_v=0.0))
            ts.append(t)
            vs.append(omega / k)
            tens.append(tn)
            ls.append(theta / k)
    return Run(samples, np.array(ts), np.array(vs), np.array(tens), np.array(ls))
