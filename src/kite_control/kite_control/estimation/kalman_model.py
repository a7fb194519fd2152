"""The Kalman filter's model and algebra: the shaft discretised exactly over any step, the Joseph update.

State x = [theta rad, omega rad/s, T N]. 3x3 in plain floats (a tenth of numpy's per-call cost at this
size); only the covariance's upper triangle is computed, then mirrored, so it stays exactly symmetric.
"""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

from kite_control.estimation.base import SensorSample
from kite_control.estimation.kalman_constants import INIT_SPEED_SIGMA_RADPS, INIT_TENSION_SIGMA_N
from kite_control.estimation.winch_model import ShaftModel, motor_angle_rad

Mat = List[List[float]]


def mat_mul(a: Mat, b: Mat) -> Mat:
    return [[a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j] for j in range(3)] for i in range(3)]


def dot3(h: List[float], x: List[float]) -> float:
    return h[0] * x[0] + h[1] * x[1] + h[2] * x[2]


def f12(a: float, dt: float) -> Tuple[float, float]:
    """f1 = int_0^dt e^{-a s} ds, f2 = int_0^dt f1(s) ds (valid for negative dt: propagation backwards)."""
    if abs(a * dt) < 1e-4:
        return dt - a * dt * dt / 2.0, dt * dt / 2.0 - a * dt ** 3 / 6.0 + a * a * dt ** 4 / 24.0
    f1 = -math.expm1(-a * dt) / a
    return f1, (dt - f1) / a


class DiscreteShaft:
    """J omega' = drive torque + T/k - b omega + w, T' = w_T: transition, input column and process noise."""

    def __init__(self, model: ShaftModel, torque_noise_nm_sqrts: float, tension_walk_n_per_sqrts: float):
        self.J, self.kt, self.kst = model.inertia, model.k_t, model.k_st
        self.a = model.friction / self.J      # 1/s, viscous decay of the speed
        self.c = 1.0 / (model.k * self.J)     # rad/s^2 per N of tension
        self.q_w = (torque_noise_nm_sqrts / self.J) ** 2
        self.q_t = tension_walk_n_per_sqrts ** 2

    def transition(self, dt: float) -> Tuple[Mat, List[float]]:
        """Phi and the input column (per unit of drive torque / J) of the exact discretisation over dt."""
        f1, f2 = f12(self.a, dt)
        e = 1.0 - self.a * f1
        c = self.c
        return [[1.0, f1, c * f2], [0.0, e, c * f1], [0.0, 0.0, 1.0]], [f2, f1, 0.0]

    def process_noise(self, dt: float, gamma: List[float], input_sigma_a: float) -> Mat:
        c, qw, qt = self.c, self.q_w, self.q_t
        d2, d3 = dt * dt, dt * dt * dt
        d4, d5 = d3 * dt, d3 * d2
        qi = (input_sigma_a ** 2) * (self.kt ** 2 + self.kst ** 2) / (self.J * self.J)
        g0, g1 = gamma[0], gamma[1]   # current sensor noise of both drives, held over the step
        q00 = qw * d3 / 3.0 + qt * c * c * d5 / 20.0 + qi * g0 * g0
        q01 = qw * d2 / 2.0 + qt * c * c * d4 / 8.0 + qi * g0 * g1
        q11 = qw * dt + qt * c * c * d3 / 3.0 + qi * g1 * g1
        q02, q12, q22 = qt * c * d3 / 6.0, qt * c * d2 / 2.0, qt * dt
        return [[q00, q01, q02], [q01, q11, q12], [q02, q12, q22]]

    def predict(self, x: List[float], p: Mat, dt: float, torque_nm: float,
                input_sigma_a: float) -> Tuple[List[float], Mat]:
        """x and P after dt with this drive torque: Phi x + gamma u, Phi P Phi^T + Q written out."""
        phi, gamma = self.transition(dt)
        u = torque_nm / self.J
        x0, x1, x2 = x
        a01, a02, a11, a12 = phi[0][1], phi[0][2], phi[1][1], phi[1][2]
        x_new = [x0 + a01 * x1 + a02 * x2 + gamma[0] * u, a11 * x1 + a12 * x2 + gamma[1] * u, x2]
        (p00, p01, p02), (_, p11, p12), (_, _, p22) = p
        m00 = p00 + a01 * p01 + a02 * p02
        m01 = p01 + a01 * p11 + a02 * p12
        m02 = p02 + a01 * p12 + a02 * p22
        m11 = a11 * p11 + a12 * p12
        m12 = a11 * p12 + a12 * p22
        q = self.process_noise(dt, gamma, input_sigma_a)
        n00 = m00 + a01 * m01 + a02 * m02 + q[0][0]
        n01 = a11 * m01 + a12 * m02 + q[0][1]
        n02 = m02 + q[0][2]
        n11 = a11 * m11 + a12 * m12 + q[1][1]
        n12 = m12 + q[1][2]
        n22 = p22 + q[2][2]
        return x_new, [[n00, n01, n02], [n01, n11, n12], [n02, n12, n22]]


def innovation_variance(p: Mat, h: List[float], r: float) -> Tuple[List[float], float]:
    """(P h^T, S = h P h^T + r) of a scalar measurement."""
    ph = [p[i][0] * h[0] + p[i][1] * h[1] + p[i][2] * h[2] for i in range(3)]
    return ph, h[0] * ph[0] + h[1] * ph[1] + h[2] * ph[2] + r


def joseph_update(x: List[float], p: Mat, z: float, h: List[float], z_pred: float, r: float,
                  gate2: Optional[float]) -> Optional[Tuple[List[float], Mat]]:
    """Scalar update in Joseph form; None if the innovation fails the gate (gate2: sigma^2, None: no gate)."""
    ph, s = innovation_variance(p, h, r)
    nu = z - z_pred
    if gate2 is not None and nu * nu > gate2 * s:
        return None
    gain = [v / s for v in ph]
    x_new = [x[i] + gain[i] * nu for i in range(3)]
    # (I - K h) P (I - K h)^T + K r K^T is a congruence: rounding cannot make it indefinite
    a = [[(1.0 if i == j else 0.0) - gain[i] * h[j] for j in range(3)] for i in range(3)]
    m = mat_mul(a, p)
    out = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    for i in range(3):
        mi, gi = m[i], gain[i]
        for j in range(i, 3):
            aj = a[j]
            out[i][j] = out[j][i] = mi[0] * aj[0] + mi[1] * aj[1] + mi[2] * aj[2] + r * gi * gain[j]
    return x_new, out


def initial_state(model: ShaftModel, s: SensorSample, r_enc: float, use_voltage: bool) -> Tuple[List[float], Mat]:
    """The encoder angle, the speed from the voltage (or 0) and the tension of eq 3.26, loosely held."""
    omega = (s.main_applied_voltage_v - model.resistance * s.main_current_a) / model.k_e if use_voltage else 0.0
    tension = max(0.0, model.tension(omega, 0.0, s.main_current_a, s.storage_current_a))  # eq 3.26
    x = [motor_angle_rad(s.encoder_count), omega, tension]
    p = [[r_enc, 0.0, 0.0], [0.0, INIT_SPEED_SIGMA_RADPS ** 2, 0.0], [0.0, 0.0, INIT_TENSION_SIGMA_N ** 2]]
    return x, p
