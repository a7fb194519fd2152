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
    return glider_mass_kg + cable_kg_per_m * max(length_m, 0.0)


def jerk_speed(m_kg: float, glider_speed: float, winch_mass_kg: float, winch_speed: float) -> float:
    """Common radial speed after the slack is taken up (momentum conserved, inelastic)."""
    return (m_kg * glider_speed + winch_mass_kg * winch_speed) / (m_kg + winch_mass_kg)
