"""MP2028 autopilot emulation (thesis 4.3, Figure 4.4): PID on the elevator around the commanded pitch,
PI on the ailerons holding the roll at zero, P on the rudder holding the heading into the wind.

Continuous-time laws: the two integrators are states of the plant's ODE, so the result does not depend
on the integration step. Gains were tuned by hand (as the thesis did) for the Aerosonde at 15-35 m/s:
pitch stiffness and damping from Cm_delta_e, roll from Cl_delta_a, heading from Cn_delta_r.
Deflection signs follow AeroSim: + elevator pitches the nose down, + aileron rolls left, + rudder yaws left.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class AutopilotGains:
    pitch_kp: float = 3.0        # rad elevator per rad pitch error
    pitch_ki: float = 2.0        # per s
    pitch_kd: float = 0.45       # rad per rad/s of pitch rate
    roll_kp: float = 1.0
    roll_ki: float = 0.3
    heading_kp: float = 1.0
    surface_limit_rad: float = 0.6
    integrator_limit: float = 0.3  # rad of deflection the integral terms may hold (anti-windup)


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def surfaces(g: AutopilotGains, pitch_sp: float, pitch: float, roll: float, yaw: float, yaw_sp: float,
             q: float, pitch_int: float, roll_int: float):
    """(elevator, aileron, rudder, d pitch_int/dt, d roll_int/dt); integrators hold rad*s of error."""
    lim = g.surface_limit_rad
    e_pitch = pitch_sp - pitch
    elev = -(g.pitch_kp * e_pitch + g.pitch_ki * pitch_int - g.pitch_kd * q)
    ail = g.roll_kp * roll + g.roll_ki * roll_int
    rud = g.heading_kp * wrap_pi(yaw - yaw_sp)
    # anti-windup: integrate only while the integral term is inside its limit or the error unwinds it
    ilim_p = g.integrator_limit / g.pitch_ki
    dpi = e_pitch if (-ilim_p < pitch_int < ilim_p or pitch_int * e_pitch < 0) else 0.0
    ilim_r = g.integrator_limit / g.roll_ki
    dri = roll if (-ilim_r < roll_int < ilim_r or roll_int * roll < 0) else 0.0
    elev = lim if elev > lim else (-lim if elev < -lim else elev)
    ail = lim if ail > lim else (-lim if ail < -lim else ail)
    rud = lim if rud > lim else (-lim if rud < -lim else rud)
    return elev, ail, rud, dpi, dri
