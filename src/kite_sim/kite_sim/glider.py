"""The glider's rotational motion: rigid-body moment equations and quaternion attitude (thesis eq
3.13-3.15). Its translation is the tether pendulum (pendulum.py): the tether is attached at the CG
(thesis 3.2), so the tether puts no moment on the glider.

Attitude quaternion (w, x, y, z), body to NED; body rates (p, q, r) in body axes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from kite_sim.aerodynamics import GliderParams


@dataclass(frozen=True)
class InertiaTerms:
    """The Gamma coefficients of the rigid-body equations with the Jxz product (eq 3.14)."""
    g1: float
    g2: float
    g3: float
    g4: float
    g5: float
    g6: float
    g7: float
    g8: float
    inv_jy: float


def inertia_terms(g: GliderParams) -> InertiaTerms:
    jx, jy, jz, jxz = g.jx, g.jy, g.jz, g.jxz
    gam = jx * jz - jxz * jxz
    return InertiaTerms(
        g1=jxz * (jx - jy + jz) / gam, g2=(jz * (jz - jy) + jxz * jxz) / gam, g3=jz / gam, g4=jxz / gam,
        g5=(jz - jx) / jy, g6=jxz / jy, g7=((jx - jy) * jx + jxz * jxz) / gam, g8=jx / gam, inv_jy=1.0 / jy)


def rate_derivatives(it: InertiaTerms, p: float, q: float, r: float, mx: float, my: float, mz: float):
    """J w_dot = M - w x (J w), solved for (p_dot, q_dot, r_dot) (eq 3.14)."""
    pd = it.g1 * p * q - it.g2 * q * r + it.g3 * mx + it.g4 * mz
    qd = it.g5 * p * r - it.g6 * (p * p - r * r) + it.inv_jy * my
    rd = it.g7 * p * q - it.g1 * q * r + it.g4 * mx + it.g8 * mz
    return pd, qd, rd


def quaternion_derivative(qw: float, qx: float, qy: float, qz: float, p: float, q: float, r: float):
    """q_dot = 1/2 q (x) [0, p, q, r] (eq 3.15)."""
    return (0.5 * (-qx * p - qy * q - qz * r), 0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q - qx * r + qz * p), 0.5 * (qw * r + qx * q - qy * p))


def rotation_matrix(qw: float, qx: float, qy: float, qz: float):
    """Body-to-NED direction cosine matrix (row-major 9-tuple) of a unit quaternion (eq 3.13)."""
    return (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy),
            2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx),
            2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy))


def body_from_ned(rot, n: float, e: float, d: float):
    """A NED vector in body axes: R^T v, R = rotation_matrix(...)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    return r00 * n + r10 * e + r20 * d, r01 * n + r11 * e + r21 * d, r02 * n + r12 * e + r22 * d


def ned_from_body(rot, x: float, y: float, z: float):
    """A body-axes vector in NED: R v."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rot
    return r00 * x + r01 * y + r02 * z, r10 * x + r11 * y + r12 * z, r20 * x + r21 * y + r22 * z


def ground_derivatives(it: InertiaTerms, qw: float, qx: float, qy: float, qz: float, q: float, my: float):
    """(p_dot, q_dot, r_dot) and q_dot of a glider resting on the ground: it can only pitch (eq 3.14-3.15
    with p = r = 0 held by the ground)."""
    return 0.0, my * it.inv_jy, 0.0, 0.5 * (-qy * q), 0.5 * (-qz * q), 0.5 * (qw * q), 0.5 * (qx * q)


def euler_from_rotation(rot):
    """(roll, pitch, yaw) in rad, ZYX convention, of a rotation_matrix(...)."""
    r00, r10, r20, r21, r22 = rot[0], rot[3], rot[6], rot[7], rot[8]
    s = -r20
    return math.atan2(r21, r22), math.asin(s if -1.0 < s < 1.0 else (1.0 if s >= 1.0 else -1.0)), math.atan2(r10, r00)


def euler_from_quaternion(qw: float, qx: float, qy: float, qz: float):
    """(roll, pitch, yaw) in rad, ZYX convention."""
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    s = 2 * (qw * qy - qz * qx)
    pitch = math.asin(1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def quaternion_from_euler(roll: float, pitch: float, yaw: float):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def normalized(qw: float, qx: float, qy: float, qz: float):
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    return qw / n, qx / n, qy / n, qz / n
