"""dx/dt of the plant at one RK4 stage, composed from the equation modules: drives.py (battery,
Sabertooth, DC motors; eq 3.25-3.27), glider.py (eq 3.13-3.15), aerodynamics.py, autopilot.py,
pendulum.py (eq 3.21, 3.28), tether.py (eq 3.29, cable drag) and wind.py.

The Plant holds the state (layout in state.py), the held inputs and the discrete modes (tether taut,
slack or detached; on the ground; crashed; winch locked; injected faults); this module only reads them.
"""
from __future__ import annotations

from math import cos, sin

from kite_sim.aerodynamics import RHO_KG_M3, aero_body
from kite_sim.autopilot import surfaces
from kite_sim.glider import (
    body_from_ned,
    euler_from_quaternion,
    euler_from_rotation,
    ground_derivatives,
    ned_from_body,
    quaternion_derivative,
    rate_derivatives,
    rotation_matrix,
)
from kite_sim.pendulum import (
    angular_accels,
    centripetal,
    coupled_radial_accel,
    force_components,
    free_radial_accel,
    velocity,
)
from kite_sim.state import ECU, EELEC, EFR, IM, IS, NSTATE, QW, QX, QY, QZ, SD, S
from kite_sim.tether import DETACHED, TAUT, drag_at_glider, system_mass

G = 9.80665
_ZERO3 = (0.0, 0.0, 0.0)


def derivative(plant, t: float, x, dm: float, ds: float, lim_m: float, lim_s: float, want_aux: bool = False):
    """dx/dt for the held inputs (duties dm, ds and current limits); with want_aux also the outputs."""
    ln, ld, phi, phid, th, thd, qw, qx, qy, qz, p, q, r, s, sd, im, i_s, ipi, iri = x[:19]
    inj = plant.injected
    drive = plant.drives.evaluate(sd, im, i_s, dm, ds, lim_m, lim_s, inj.sag_v, inj.storage_slip)
    if plant.crashed:
        return _crashed(plant, t, x, drive, want_aux)
    vm, vs, im, i_s, vb, dim, dis, ws, f_w, p_cu, p_fr = drive
    m = system_mass(plant.glider.mass_kg, plant.cable_kpm, ln)                      # eq 3.29
    cp, sp, ct, st = cos(phi), sin(phi), cos(th), sin(th)
    vx, vy, vz = velocity(ln, ld, phid, thd, cp, sp, ct, st)                       # eq 3.21's frame
    wn, we, wd = plant.wind.ned(t)
    rot = rotation_matrix(qw, qx, qy, qz)                                          # eq 3.13
    roll, pitch, yaw = euler_from_rotation(rot)
    pitch_sp = plant.pitch_sp if inj.stall_pitch is None else inj.stall_pitch
    elev, ail, rud, dpi, dri = surfaces(plant.gains, pitch_sp, pitch, roll, yaw, plant.yaw_sp, q, ipi, iri)
    an, ae, ad = -vx - wn, vy - we, -vz - wd                                       # air-relative velocity, NED
    fx, fy, fz, mx, my, mz, va, alpha, beta, lift, in_range = _aero(plant, rot, an, ae, ad, p, q, r, elev, ail, rud)
    fpx, fpy, fpz = _pendulum_force(plant, rot, fx, fy, fz, m, ln, cp, sp, ct, st, (vx, vy, vz), (wn, we, wd))
    f_r, f_phi, f_th = force_components(fpx, fpy, fpz, cp, sp, ct, st)
    cent = centripetal(ln, phid, thd, cp)                                           # eq 3.21
    ldd, sdd, tension = _radial(plant, f_r, cent, m, f_w)
    phidd, thdd = angular_accels(ln, ld, phid, thd, cp, sp, m, f_phi, f_th)         # eq 3.21
    thdd_free = thdd
    if plant.on_ground:      # resting on the ground: vertical and sideways motion held by the ground; pitch only
        phidd = thdd = 0.0
        pd, qd, rd, dqw, dqx, dqy, dqz = ground_derivatives(plant.inertia, qw, qx, qy, qz, q, my)
    else:
        pd, qd, rd = rate_derivatives(plant.inertia, p, q, r, mx, my, mz)               # eq 3.14
        dqw, dqx, dqy, dqz = quaternion_derivative(qw, qx, qy, qz, p, q, r)            # eq 3.15
    dx = [ld, ldd, phid, phidd, thd, thdd, dqw, dqx, dqy, dqz, pd, qd, rd, sd, sdd, dim, dis,
          dpi, dri, tension * sd, -(vm * im + vs * i_s), p_cu, p_fr]
    aux = None
    if want_aux:
        aux = _outputs(t, x, drive, tension, (va, alpha, beta, lift, in_range), thdd_free, (wn, we, wd),
                       (-vx, vy, -vz), (elev, ail, rud), (roll, pitch, yaw))
    return dx, aux


def _crashed(plant, t: float, x, drive, want_aux: bool):
    """The glider lies where it hit: only the winch moves (on its own, T = 0)."""
    vm, vs, im, i_s, vb, dim, dis, ws, f_w, p_cu, p_fr = drive
    sd = x[SD]
    dx = [0.0] * NSTATE
    sdd = 0.0 if plant.injected.drum_jammed else f_w / plant.winch.mass_kg
    dx[S], dx[SD], dx[IM], dx[IS], dx[EELEC] = sd, sdd, dim, dis, -(vm * im + vs * i_s)
    dx[ECU], dx[EFR] = p_cu, p_fr
    aux = None
    if want_aux:
        aux = _outputs(t, x, drive, 0.0, (0.0, 0.0, 0.0, 0.0, True), 0.0, _ZERO3, _ZERO3, _ZERO3, None)
    return dx, aux


def _aero(plant, rot, an: float, ae: float, ad: float, p: float, q: float, r: float, elev: float, ail: float,
          rud: float):
    """aero_body's (fx, fy, fz, mx, my, mz, va, alpha, beta, lift, in_range), body axes; zeros when off."""
    if not plant.aero_on:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    u, v, w = body_from_ned(rot, an, ae, ad)
    return aero_body(plant.glider, u, v, w, p, q, r, elev, ail, rud, plant.flap_rad, plant.spoiler)


def _pendulum_force(plant, rot, fx: float, fy: float, fz: float, m: float, ln: float, cp: float, sp: float,
                    ct: float, st: float, vel, wind):
    """F of eq 3.21 in the pendulum frame: the aerodynamic force, gravity, and the cable's drag (ours)."""
    fn, fe, fd = ned_from_body(rot, fx, fy, fz)
    fpx, fpy, fpz = -fn, fe, -fd - m * G                                 # F = F_aero + [0, 0, -m g]
    if plant.cable_cd > 0.0 and plant.tether != DETACHED:
        cx, cy, cz = drag_at_glider(RHO_KG_M3, plant.cable_cd, plant.cable_d, ln, (cp * st, sp, cp * ct),
                                    vel, (-wind[0], wind[1], -wind[2]))
        fpx, fpy, fpz = fpx + cx, fpy + cy, fpz + cz
    return fpx, fpy, fpz


def _radial(plant, f_r: float, cent: float, m: float, f_w: float):
    """(l_ddot, s_ddot, tension): the glider's and the cable's acceleration for the tether's state."""
    jammed = plant.injected.drum_jammed
    if plant.tether == TAUT and (plant.winch_locked or jammed):
        return 0.0, 0.0, f_r + m * cent                                 # fixed tether: l constant
    if plant.tether == TAUT:
        ldd, tension = coupled_radial_accel(f_r, cent, m, f_w, plant.winch.mass_kg)   # eq 3.28
        return ldd, ldd, tension
    sdd = 0.0 if jammed else f_w / plant.winch.mass_kg                   # slack: the winch runs on its own
    return free_radial_accel(f_r, cent, m), sdd, 0.0


def _outputs(t: float, x, drive, tension: float, air, thdd_free: float, wind, vel, surf, attitude):
    """What truth(), analog() and the event checks read at a state (the RK4 first stage's evaluation);
    air: (airspeed, alpha, beta, lift, in_range) from aero_body."""
    vm, vs, im, i_s, vb, _, _, ws = drive[:8]
    va, alpha, beta, lift, in_range = air
    roll, pitch, yaw = attitude if attitude is not None else euler_from_quaternion(x[QW], x[QX], x[QY], x[QZ])
    return dict(t=t, tension=tension, va=va, alpha=alpha, beta=beta, lift=lift, thdd_free=thdd_free, wind=wind,
                vel=vel, vm=vm, vs=vs, im=im, i_s=i_s, vb=vb, surf=surf, ws=ws, in_range=in_range, roll=roll,
                pitch=pitch, yaw=yaw)
