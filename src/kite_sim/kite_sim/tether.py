"""The tether: a straight single link with its mass lumped at the glider (thesis eq 3.29, cable linear
density 0.003 kg/m, Table 5.1), that can go slack, be released or break.

When taut, the cable paid out by the winch s equals the glider's distance l (the constraint of eq 3.28).
When the coupled solution would need a negative tension the tether goes slack: the winch and the glider
move on their own (T = 0) until the glider takes up the slack (s <= l again), when an inelastic jerk
gives both the common speed that conserves their momentum. Release and break are permanent slack.
"""
from __future__ import annotations

TAUT, SLACK, DETACHED = 'taut', 'slack', 'detached'


def system_mass(glider_mass_kg: float, cable_kg_per_m: float, length_m: float) -> float:
    """Glider mass plus the lumped cable mass (eq 3.29)."""
    return glider_mass_kg + cable_kg_per_m * length_m


def jerk_speed(m_kg: float, glider_speed: float, winch_mass_kg: float, winch_speed: float) -> float:
    """Common radial speed after the slack is taken up (momentum conserved, inelastic)."""
    return (m_kg * glider_speed + winch_mass_kg * winch_speed) / (m_kg + winch_mass_kg)


# Two-point Gauss-Legendre nodes and weights on [0, 1] for the drag integral along the cable.
_GL = ((0.5 - 0.5 / 3 ** 0.5, 0.5), (0.5 + 0.5 / 3 ** 0.5, 0.5))


def drag_at_glider(rho: float, cd: float, diameter_m: float, length_m: float, e_r, v_glider, wind):
    """Aerodynamic drag of the straight tether, moved to the glider (not in eq 3.29: our addition).

    A point at fraction xi of the length moves at xi times the glider's velocity normal to the tether;
    only the air flow normal to the cable drags (cross-flow principle). The force at the glider that
    gives the same moment about the winch is the integral of xi * dF (2-point Gauss). Vectors are
    3-tuples in one frame; returns the force 3-tuple.
    """
    if cd <= 0.0 or length_m <= 0.0:
        return 0.0, 0.0, 0.0
    er0, er1, er2 = e_r
    vr = v_glider[0] * er0 + v_glider[1] * er1 + v_glider[2] * er2
    gn0, gn1, gn2 = v_glider[0] - vr * er0, v_glider[1] - vr * er1, v_glider[2] - vr * er2
    wr = wind[0] * er0 + wind[1] * er1 + wind[2] * er2
    wn0, wn1, wn2 = wind[0] - wr * er0, wind[1] - wr * er1, wind[2] - wr * er2
    k = -0.5 * rho * cd * diameter_m * length_m
    f0 = f1 = f2 = 0.0
    for xi, w in _GL:
        a0, a1, a2 = xi * gn0 - wn0, xi * gn1 - wn1, xi * gn2 - wn2
        s = k * w * xi * (a0 * a0 + a1 * a1 + a2 * a2) ** 0.5
        f0, f1, f2 = f0 + s * a0, f1 + s * a1, f2 + s * a2
    return f0, f1, f2
