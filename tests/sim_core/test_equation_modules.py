"""The equation modules the plant's derivative calls (dynamics.py): pendulum, DC motor, drives, glider frames."""
import math
import random

import pytest

from kite_model.winch import THESIS_WINCH
from kite_sim import dc_motor, glider, pendulum
from kite_sim.aerodynamics import AEROSONDE
from kite_sim.battery import BatteryParams
from kite_sim.drives import Drives
from kite_sim.winch import WinchModel

G = 9.80665


def _trig(phi, theta):
    return math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)


def _position(l_m, phi, theta):
    cp, sp, ct, st = _trig(phi, theta)
    return l_m * cp * st, l_m * sp, l_m * cp * ct


def test_pendulum_velocity_is_the_derivative_of_the_position():
    l_m, ld, phi, phid, th, thd, h = 120.0, 1.5, 0.2, -0.03, 0.7, 0.05, 1e-6
    v = pendulum.velocity(l_m, ld, phid, thd, *_trig(phi, th))
    p1 = _position(l_m + ld * h, phi + phid * h, th + thd * h)
    p0 = _position(l_m - ld * h, phi - phid * h, th - thd * h)
    for a, b0, b1 in zip(v, p0, p1, strict=True):
        assert a == pytest.approx((b1 - b0) / (2 * h), rel=1e-6)


def test_force_components_are_those_of_an_orthonormal_frame():
    f = (3.0, -4.0, 12.0)
    f_r, f_phi, f_th = pendulum.force_components(*f, *_trig(0.3, 1.1))
    assert f_r ** 2 + f_phi ** 2 + f_th ** 2 == pytest.approx(sum(c * c for c in f), rel=1e-12)


def test_a_free_pendulum_under_gravity_falls_as_a_point_mass():
    """Slack tether (T = 0): eq 3.21 in spherical coordinates must reproduce free fall in Cartesian ones."""
    m, y = 8.5, [100.0, 2.0, 0.1, 0.02, 0.6, -0.04]          # l, l', phi, phi', theta, theta'

    def deriv(s):
        ln, ld, phi, phid, th, thd = s
        cp, sp, ct, st = _trig(phi, th)
        f_r, f_phi, f_th = pendulum.force_components(0.0, 0.0, -m * G, cp, sp, ct, st)
        cent = pendulum.centripetal(ln, phid, thd, cp)
        phidd, thdd = pendulum.angular_accels(ln, ld, phid, thd, cp, sp, m, f_phi, f_th)
        return [ld, pendulum.free_radial_accel(f_r, cent, m), phid, phidd, thd, thdd]

    p0 = _position(y[0], y[2], y[4])
    v0 = pendulum.velocity(y[0], y[1], y[3], y[5], *_trig(y[2], y[4]))
    h, n = 0.001, 2000
    for _ in range(n):
        k1 = deriv(y)
        k2 = deriv([a + 0.5 * h * b for a, b in zip(y, k1, strict=True)])
        k3 = deriv([a + 0.5 * h * b for a, b in zip(y, k2, strict=True)])
        k4 = deriv([a + h * b for a, b in zip(y, k3, strict=True)])
        y = [a + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4, strict=True)]
    t = h * n
    expected = (p0[0] + v0[0] * t, p0[1] + v0[1] * t, p0[2] + v0[2] * t - 0.5 * G * t * t)
    for a, b in zip(_position(y[0], y[2], y[4]), expected, strict=True):
        assert a == pytest.approx(b, abs=1e-6)


def test_coupled_radial_accel_is_newton_for_the_winch_too():
    """eq 3.28: the tension it returns accelerates the winch's inertia with the winch's own force."""
    m, mw, f_r, cent, f_w = 9.0, 4.6, 310.0, 0.8, -120.0
    ldd, tension = pendulum.coupled_radial_accel(f_r, cent, m, f_w, mw)
    assert mw * ldd == pytest.approx(f_w + tension, rel=1e-12)
    assert m * ldd == pytest.approx(f_r + m * cent - tension, rel=1e-12)


def test_at_emf_forms_are_the_motor_equations():
    m = THESIS_WINCH.main
    v, w = 12.0, 150.0
    e = m.k_e_vs_per_rad * w
    i = dc_motor.current_at_emf(v, e, m.resistance_ohm)
    assert i == dc_motor.quasi_static_current(m, v, w)
    assert dc_motor.current_rate_at_emf(v, i, e, m.resistance_ohm, m.inductance_h) == pytest.approx(0.0, abs=1e-9)
    assert dc_motor.steady_speed(m, v, i) == pytest.approx(w, rel=1e-12)
    assert dc_motor.free_speed_radps(m, v) == pytest.approx(dc_motor.steady_speed(m, v, 0.0), rel=1e-12)


@pytest.mark.parametrize('sd,dm,ds', [(0.0, 0.3, 0.0), (2.5, 0.6, 0.1), (-1.5, -0.4, 0.05)])
def test_full_electrical_drives_settle_on_the_quasi_static_ones(sd, dm, ds):
    """At a constant cable speed the L di/dt model's currents settle where L di/dt = 0 puts them (eq 3.27)."""
    wm = WinchModel.from_params(THESIS_WINCH)
    quasi, full = Drives(wm, BatteryParams(), False), Drives(wm, BatteryParams(), True)
    q = quasi.evaluate(sd, 0.0, 0.0, dm, ds, 50.0, 50.0, 0.0, None)
    im = i_s = 0.0
    for _ in range(20000):   # 2 s at 0.1 ms, far beyond L/R = 2 ms
        _, _, _, _, _, dim, dis, *_ = full.evaluate(sd, im, i_s, dm, ds, 50.0, 50.0, 0.0, None)
        im, i_s = im + 1e-4 * dim, i_s + 1e-4 * dis
    f = full.evaluate(sd, im, i_s, dm, ds, 50.0, 50.0, 0.0, None)
    assert f[2] == pytest.approx(q[2], abs=1e-6) and f[3] == pytest.approx(q[3], abs=1e-6)   # currents
    assert f[4] == pytest.approx(q[4], abs=1e-6)                                             # battery voltage
    assert f[8] == pytest.approx(q[8], abs=1e-6)                                             # cable force


def test_quasi_static_current_limit_holds_the_limit():
    drives = Drives(WinchModel.from_params(THESIS_WINCH), BatteryParams(), False)
    vm, _, im, _, vb, *_ = drives.evaluate(0.0, 0.0, 0.0, 1.0, 0.0, 25.0, 25.0, 0.0, None)   # stalled, full duty
    assert im == pytest.approx(25.0, rel=1e-12) and 0.0 < vm < vb


def test_glider_frames_and_angles():
    rng = random.Random(4)
    it = glider.inertia_terms(AEROSONDE)
    for _ in range(20):
        roll, pitch, yaw = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3.0, 3.0)
        q = glider.quaternion_from_euler(roll, pitch, yaw)
        rot = glider.rotation_matrix(*q)
        assert glider.euler_from_rotation(rot) == pytest.approx((roll, pitch, yaw), abs=1e-9)
        assert glider.euler_from_rotation(rot) == pytest.approx(glider.euler_from_quaternion(*q), abs=1e-12)
        v = (rng.uniform(-20, 20), rng.uniform(-5, 5), rng.uniform(-5, 5))
        assert glider.ned_from_body(rot, *glider.body_from_ned(rot, *v)) == pytest.approx(v, abs=1e-12)
        qr, my = rng.uniform(-0.5, 0.5), rng.uniform(-30, 30)
        ground = glider.ground_derivatives(it, *q, qr, my)
        assert ground[:3] == pytest.approx(glider.rate_derivatives(it, 0.0, qr, 0.0, 0.0, my, 0.0), abs=1e-12)
        assert ground[3:] == pytest.approx(glider.quaternion_derivative(*q, 0.0, qr, 0.0), abs=1e-12)
