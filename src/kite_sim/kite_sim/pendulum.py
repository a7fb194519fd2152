"""The tethered glider as a single-link spherical pendulum (thesis eq 3.21) coupled to the winch (eq 3.28).

Pendulum frame (DESIGN.md section 4): x downwind, z up; r = l e_r with
e_r = [cos(phi) sin(theta), sin(phi), cos(phi) cos(theta)] (theta from the vertical in the wind plane,
phi out of it). It is the NED frame turned 180 deg about East (the wind blows towards South):
x = -N, y = E, z = -D.

The functions take cp, sp, ct, st = cos(phi), sin(phi), cos(theta), sin(theta): the plant computes them
once per derivative.
"""
from __future__ import annotations


def velocity(l_m: float, ld: float, phid: float, thetad: float, cp: float, sp: float, ct: float, st: float):
    """Glider velocity in the pendulum frame: l_dot e_r + l phi_dot e_phi + l theta_dot cos(phi) e_theta."""
    a, b = l_m * phid, l_m * thetad * cp
    return (ld * cp * st - a * sp * st + b * ct, ld * sp + a * cp, ld * cp * ct - a * sp * ct - b * st)


def force_components(fx: float, fy: float, fz: float, cp: float, sp: float, ct: float, st: float):
    """(F.e_r, F.e_phi, F.e_theta) of a force in the pendulum frame, with
    e_phi = [-sin(phi) sin(theta), cos(phi), -sin(phi) cos(theta)] and e_theta = [cos(theta), 0, -sin(theta)]."""
    return (fx * cp * st + fy * sp + fz * cp * ct, -fx * sp * st + fy * cp - fz * sp * ct, fx * ct - fz * st)


def centripetal(l_m: float, phid: float, thetad: float, cp: float) -> float:
    """l phi_dot^2 + l theta_dot^2 cos^2(phi) (eq 3.21)."""
    return l_m * (phid * phid + thetad * thetad * cp * cp)


def angular_accels(l_m: float, ld: float, phid: float, thetad: float, cp: float, sp: float, m_kg: float,
                   f_phi: float, f_theta: float):
    """(phi_ddot, theta_ddot) of eq 3.21 for the force components F.e_phi and F.e_theta."""
    phidd = f_phi / (m_kg * l_m) - 2.0 * ld * phid / l_m - thetad * thetad * sp * cp
    thdd = f_theta / (m_kg * l_m * cp) - 2.0 * ld * thetad / l_m + 2.0 * phid * thetad * sp / cp
    return phidd, thdd


def coupled_radial_accel(f_r: float, cent: float, m_kg: float, winch_force_n: float, winch_mass_kg: float):
    """Taut tether: l_ddot = [F.e_r + m cent + F_w] / (m + M_w) (eq 3.28, DESIGN.md section 4).

    F_w is the winch's force on the cable in the pay-out direction (k K_t i - k^2 b l_dot, plus the
    storage drive), M_w = J k^2 its inertia seen at the cable. Returns (l_ddot, tension) with the tension
    from eq 3.21: T = F.e_r + m cent - m l_ddot (negative means the tether would go slack).
    """
    ldd = (f_r + m_kg * cent + winch_force_n) / (m_kg + winch_mass_kg)
    return ldd, f_r + m_kg * cent - m_kg * ldd


def free_radial_accel(f_r: float, cent: float, m_kg: float) -> float:
    """Slack or detached tether (T = 0): l_ddot = F.e_r / m + cent (eq 3.21)."""
    return f_r / m_kg + cent
