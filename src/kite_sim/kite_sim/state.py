"""The plant's state vector: one flat list of floats (a list, not an object: the RK4 loop is hot).

- the pendulum (eq 3.21): L = l (glider distance, m), LD = l_dot, PHI, PHID, TH, THD (phi, theta and rates)
- the glider's attitude quaternion QW..QZ (body to NED, eq 3.13) and body rates P, Q, R (eq 3.14)
- the winch cable S = s (paid out, m; s = l while taut, eq 3.28) and SD = s_dot
- the motor currents IM, IS (states only with the full electrical model, eq 3.27)
- the autopilot's pitch and roll integrators IPI, IRI
- integrated energies, J: EMECH (tension work on the winch), EELEC (generated), ECU (copper), EFR (friction)
"""
from __future__ import annotations

from typing import List

from kite_sim.glider import quaternion_from_euler

L, LD, PHI, PHID, TH, THD, QW, QX, QY, QZ, P, Q, R, S, SD, IM, IS, IPI, IRI, EMECH, EELEC, ECU, EFR = range(23)
NSTATE = 23


def at_rest(length_m: float, theta_rad: float, pitch_rad: float, yaw_rad: float) -> List[float]:
    """The glider still at distance length_m on a taut tether (s = l), wings level."""
    x = [0.0] * NSTATE
    x[L] = x[S] = length_m
    x[TH] = theta_rad
    x[QW], x[QX], x[QY], x[QZ] = quaternion_from_euler(0.0, pitch_rad, yaw_rad)
    return x
