"""Glider aerodynamics: the Aerosonde (AeroSim) linear derivatives with flaps and spoilers (thesis 5.3).

Data: /work/shared/docs/aerosonde.md (AeroSim `aerosondeconfig`; thesis Tables 4.1, 5.1, 7.2). Body axes
(x forward, y right, z down). Coefficients are linear in alpha, beta, the surface deflections and the
non-dimensional rates (q c/2V, p b/2V, r b/2V); the drag polar is CD0 + (CL - CLmind)^2 / (pi e AR).
As AeroSim does, the coefficient inputs are clamped to the model's validity (alpha -0.1..0.3 rad, beta
+-0.5 rad, airspeed 15..50 m/s for the rate terms); the caller is told when it is outside (stall below
15 m/s is an event). Spoiler s in 0..1: lift * (1 - s), drag * (1 + s) (thesis 5.3: 100 % = zero lift,
double drag, linear between). Not modelled: the CL_alpha_dot / Cm_alpha_dot terms (they need alpha-dot;
small at the slow motions of tethered flight) and the aerodynamic-centre offset from the CG (0.0135 m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from math import asin, atan2, cos, sin, sqrt

RHO_KG_M3 = 1.225          # sea-level ISA air density
ALPHA_MIN, ALPHA_MAX = -0.1, 0.3
BETA_MAX = 0.5
V_MIN, V_MAX = 15.0, 50.0  # AeroSim's airspeed validity; below V_MIN the thesis flags a stall


@dataclass(frozen=True)
class GliderParams:
    label: str
    mass_kg: float
    span_m: float
    chord_m: float
    area_m2: float
    jx: float
    jy: float
    jz: float
    jxz: float
    cl0: float = 0.23
    cl_alpha: float = 5.6106
    cl_flap: float = 0.74
    cl_elev: float = 0.13
    cl_q: float = 7.9543
    cd0: float = 0.0434
    cl_mind: float = 0.23
    cd_flap: float = 0.1467
    cd_elev: float = 0.0135
    cd_ail: float = 0.0302
    cd_rud: float = 0.0303
    oswald: float = 0.75
    cy_beta: float = -0.83
    cy_ail: float = -0.075
    cy_rud: float = 0.1914
    cm0: float = 0.135
    cm_alpha: float = -2.7397
    cm_flap: float = 0.0467
    cm_elev: float = -0.9918
    cm_q: float = -38.2067
    cl_beta: float = -0.13     # rolling moment coefficients (C_l)
    cl_ail_roll: float = -0.1695
    cl_rud_roll: float = 0.0024
    cl_p: float = -0.5051
    cl_r: float = 0.2519
    cn_beta: float = 0.0726
    cn_ail: float = 0.0108
    cn_rud: float = -0.0693
    cn_p: float = -0.069
    cn_r: float = -0.0946

    @property
    def aspect_ratio(self) -> float:
        return self.span_m * self.span_m / self.area_m2

    @cached_property
    def k_induced(self) -> float:
        """1 / (pi e AR) of the drag polar."""
        return 1.0 / (math.pi * self.oswald * self.aspect_ratio)

    @cached_property
    def coeffs(self) -> tuple:
        """Everything aero_body reads, as one tuple (one lookup in the hot loop instead of ~40)."""
        return (self.chord_m, self.span_m, 0.5 * RHO_KG_M3 * self.area_m2, self.cl0, self.cl_alpha, self.cl_flap,
                self.cl_elev, self.cl_q, self.cl_mind, self.cd0, self.k_induced, self.cd_flap, self.cd_elev,
                self.cd_ail, self.cd_rud, self.cy_beta, self.cy_ail, self.cy_rud, self.cl_beta, self.cl_ail_roll,
                self.cl_rud_roll, self.cl_p, self.cl_r, self.cm0, self.cm_alpha, self.cm_flap, self.cm_elev,
                self.cm_q, self.cn_beta, self.cn_ail, self.cn_rud, self.cn_p, self.cn_r)


# Thesis Chapters 4-6: the Aerosonde with the empty mass 8.5 kg and its inertias (Table 5.1).
AEROSONDE = GliderParams(label='aerosonde (AeroSim, 8.5 kg, thesis Table 5.1)', mass_kg=8.5,
                         span_m=2.8956, chord_m=0.189941, area_m2=0.55,
                         jx=0.7795, jy=1.122, jz=1.752, jxz=0.1211)


def _spirit100() -> GliderParams:
    """Spirit 100 (Table 9.1 geometry and mass) with the Aerosonde's coefficients: a SCALED stand-in.

    The thesis's identified Spirit derivatives (Table 9.4) disagree between methods and made its
    simulations unstable, so the Aerosonde coefficients are kept and the inertias scaled by
    mass * length^2 (span for roll and yaw, chord for pitch).
    """
    a, m, b, c = AEROSONDE, 2.08, 2.52, 0.246
    sm, sb, sc = m / a.mass_kg, (b / a.span_m) ** 2, (c / a.chord_m) ** 2
    return replace(a, label='spirit100 (Table 9.1 geometry, Aerosonde coefficients SCALED)', mass_kg=m,
                   span_m=b, chord_m=c, area_m2=0.615, jx=a.jx * sm * sb, jy=a.jy * sm * sc,
                   jz=a.jz * sm * sb, jxz=a.jxz * sm * sb)


SPIRIT100 = _spirit100()
PRESETS = {'aerosonde': AEROSONDE, 'spirit100': SPIRIT100}


def aero_body(g: GliderParams, u: float, v: float, w: float, p: float, q: float, r: float,
              elev: float, ail: float, rud: float, flap: float, spoiler: float):
    """Aerodynamic force and moment in body axes for air-relative body velocity (u, v, w).

    Returns (fx, fy, fz, mx, my, mz, airspeed, alpha, beta, lift, in_range).
    """
    va2 = u * u + v * v + w * w
    va = sqrt(va2)
    if va < 1e-6:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False
    alpha = atan2(w, u)
    sb = v / va
    sb = 1.0 if sb > 1.0 else (-1.0 if sb < -1.0 else sb)
    beta = asin(sb)
    a = ALPHA_MIN if alpha < ALPHA_MIN else (ALPHA_MAX if alpha > ALPHA_MAX else alpha)
    bt = -BETA_MAX if beta < -BETA_MAX else (BETA_MAX if beta > BETA_MAX else beta)
    vr = V_MIN if va < V_MIN else (V_MAX if va > V_MAX else va)
    in_range = a == alpha and bt == beta and vr == va
    (chord, span, half_rho_s, cl0, cl_a, cl_f, cl_e, cl_q, cl_mind, cd0, k_ind, cd_f, cd_e, cd_a, cd_r,
     cy_b, cy_a, cy_r, croll_b, croll_a, croll_r, croll_p, croll_r_rate, cm0, cm_a, cm_f, cm_e, cm_q,
     cn_b, cn_a, cn_r, cn_p, cn_rr) = g.coeffs
    inv2v = 0.5 / vr
    qc = q * chord * inv2v
    pb = p * span * inv2v
    rb = r * span * inv2v
    cl = cl0 + cl_a * a + cl_f * flap + cl_e * elev + cl_q * qc
    dcl = cl - cl_mind
    cd = cd0 + dcl * dcl * k_ind + cd_f * abs(flap) + cd_e * abs(elev) + cd_a * abs(ail) + cd_r * abs(rud)
    if spoiler:
        cl *= 1.0 - spoiler   # thesis 5.3 spoilers
        cd *= 1.0 + spoiler
    cy = cy_b * bt + cy_a * ail + cy_r * rud
    qs = half_rho_s * va2
    lift, drag, side = qs * cl, qs * cd, qs * cy
    ca, sa, cb = cos(alpha), sin(alpha), cos(beta)
    # wind axes -> body axes (drag along -airspeed, lift perpendicular in the x-z plane)
    fx = -drag * ca * cb - side * ca * sb + lift * sa
    fy = -drag * sb + side * cb
    fz = -drag * sa * cb - side * sa * sb - lift * ca
    c_roll = croll_b * bt + croll_a * ail + croll_r * rud + croll_p * pb + croll_r_rate * rb
    c_m = cm0 + cm_a * a + cm_f * flap + cm_e * elev + cm_q * qc
    c_n = cn_b * bt + cn_a * ail + cn_r * rud + cn_p * pb + cn_rr * rb
    qsb = qs * span
    return fx, fy, fz, qsb * c_roll, qs * chord * c_m, qsb * c_n, va, alpha, beta, lift, in_range
