"""MP2028 autopilot emulation (thesis 4.3, Figure 4.4): PID on the elevator around the commanded pitch,
PI on the ailerons holding the roll at zero, P on the rudder holding the heading into the wind.

Continuous-time laws: the two integrators are states of the plant's ODE, so the result does not depend
on the integration step. The thesis gives no gains (4.3); ours and how they were chosen are in
docs/sim.md ("Autopilot"). Anti-windup is by clamping: an integrator stops only while its surface is
saturated and the error would drive it further, so the integral can hold any trim the surface has.
Deflection signs follow AeroSim: + elevator pitches the nose down, + aileron rolls left, + rudder yaws left.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Mapping


@dataclass(frozen=True)
class AutopilotGains:
    pitch_kp: float = 6.0          # rad elevator per rad pitch error
    pitch_ki: float = 8.0          # rad elevator per rad s of pitch error
    pitch_kd: float = 0.6          # rad elevator per rad/s of pitch rate
    roll_kp: float = 1.0           # rad aileron per rad roll
    roll_ki: float = 0.3           # rad aileron per rad s of roll
    heading_kp: float = 1.0        # rad rudder per rad heading error
    surface_limit_rad: float = 0.6

    @classmethod
    def from_mapping(cls, values: Mapping[str, float]) -> 'AutopilotGains':
        """The scenario's glider.autopilot section (keys as the fields; missing keys keep the default)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: float(v) for k, v in values.items() if k in names})


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _clamped(u: float, lim: float) -> float:
    return lim if u > lim else (-lim if u < -lim else u)


def _integrate(u: float, lim: float, du_per_integral: float, err: float) -> float:
    """Clamping anti-windup: d(integral)/dt = err unless u is saturated and integrating pushes it further."""
    if (u >= lim and du_per_integral * err > 0.0) or (u <= -lim and du_per_integral * err < 0.0):
        return 0.0
    return err


def surfaces(g: AutopilotGains, pitch_sp: float, pitch: float, roll: float, yaw: float, yaw_sp: float,
             q: float, pitch_int: float, roll_int: float):
    """(elevator, aileron, rudder, d pitch_int/dt, d roll_int/dt); integrators hold rad*s of error."""
    lim = g.surface_limit_rad
    e_pitch = pitch_sp - pitch
    elev = -(g.pitch_kp * e_pitch + g.pitch_ki * pitch_int - g.pitch_kd * q)
    ail = g.roll_kp * roll + g.roll_ki * roll_int
    rud = g.heading_kp * wrap_pi(yaw - yaw_sp)
    dpi = _integrate(elev, lim, -g.pitch_ki, e_pitch)
    dri = _integrate(ail, lim, g.roll_ki, roll)
    return _clamped(elev, lim), _clamped(ail, lim), _clamped(rud, lim), dpi, dri
