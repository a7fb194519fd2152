"""The most electrical power a winch can return per unit of mechanical power: the bound that Table 6.4's
efficiencies are held against (docs/sim.md, "What the thesis says and what we get").

Steady reel-out at motor speed w and generating current i > 0 (eq 3.23-3.27 at constant speed, in the
generator's sense): the tension's torque is K_t i + b w, so P_mech = (K_t i + b w) w; the terminal voltage
is K_e w - R i, so P_elec = (K_e w - R i) i. The Sabertooth applies at most V_max, so w <= (V_max + R i)/K_e.
A cycle's efficiency (net electrical over net mechanical energy) cannot exceed its reel-out's: the reel-in
costs its mechanical work plus its losses, and taking equal amounts from a ratio below 1 lowers it.
"""
from __future__ import annotations

from dataclasses import dataclass

GRID = 2000


@dataclass(frozen=True)
class Bound:
    efficiency: float
    motor_speed_radps: float
    current_a: float


def reel_out_efficiency(k_e: float, k_t: float, r_ohm: float, b_nms: float, current_a: float,
                        speed_radps: float) -> float:
    """P_elec / P_mech of a steady reel-out (eq 3.23-3.27); 0 below the short-circuit speed R i / K_e."""
    p_elec = (k_e * speed_radps - r_ohm * current_a) * current_a
    p_mech = (k_t * current_a + b_nms * speed_radps) * speed_radps
    return max(0.0, p_elec / p_mech) if p_mech > 0 else 0.0


def max_speed_radps(k_e: float, r_ohm: float, current_a: float, v_max: float) -> float:
    """The fastest steady reel-out at this current that the drive's V_max allows."""
    return (v_max + r_ohm * current_a) / k_e


def best_reel_out(k_e: float, k_t: float, r_ohm: float, b_nms: float, current_a: float, v_max: float) -> Bound:
    """The highest reel-out efficiency at this current over every speed the drive allows."""
    w_hi = max_speed_radps(k_e, r_ohm, current_a, v_max)
    best = Bound(0.0, 0.0, current_a)
    for n in range(1, GRID + 1):
        w = w_hi * n / GRID
        eta = reel_out_efficiency(k_e, k_t, r_ohm, b_nms, current_a, w)
        if eta > best.efficiency:
            best = Bound(eta, w, current_a)
    return best


def peak_efficiency(k_e: float, k_t: float, r_ohm: float, b_nms: float, v_max: float, i_max: float) -> Bound:
    """The winch's peak generating efficiency over every current up to i_max and every allowed speed."""
    best = Bound(0.0, 0.0, 0.0)
    for n in range(1, 201):
        b = best_reel_out(k_e, k_t, r_ohm, b_nms, i_max * n / 200, v_max)
        if b.efficiency > best.efficiency:
            best = b
    return best
