"""The Kalman filter: ramps and steps against the model's truth, covariance health, bad encoder streams."""
import dataclasses
import math

import numpy as np
import pytest
from synth import simulate

from kite_control.estimation import make_estimator
from kite_control.estimation.base import SensorSample
from kite_control.estimation.kalman import KalmanEstimator
from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import THESIS_WINCH

K = THESIS_WINCH.k


def run(est, samples):
    return [est.update(s) for s in samples]


def test_constant_speed_ramp_converges_to_speed_and_tension():
    # V and T chosen so that the motor settles at a steady speed; the truth is the model's own
    r = simulate(3.0, lambda t: 12.0, lambda t: 80.0, omega0=400.0, current_noise_a=0.0)
    out = run(KalmanEstimator(), r.samples)
    late = r.t > 1.5
    speed = np.array([o.cable_speed_mps for o in out])
    tension = np.array([o.tension_n for o in out])
    assert np.max(np.abs(speed[late] - r.speed_mps[late])) < 0.01
    # the tension follows from the encoder's quantised acceleration: a few N of ripple, no bias
    assert np.sqrt(np.mean((tension[late] - 80.0) ** 2)) < 3.0 and np.max(np.abs(tension[late] - 80.0)) < 6.0
    assert abs(np.mean(tension[late]) - 80.0) < 0.5
    length = np.array([o.cable_length_m for o in out])
    assert np.max(np.abs(length[late] - r.length_m[late])) < 2 * 2 * math.pi / COUNTS_PER_REV / K
    assert out[-1].valid and out[-1].estimator == 'kalman'


def test_tension_step_is_followed_within_a_quarter_second():
    r = simulate(3.0, lambda t: 12.0, lambda t: 40.0 if t < 1.5 else 140.0, omega0=400.0)
    out = run(KalmanEstimator(), r.samples)
    tension = np.array([o.tension_n for o in out])
    before = (r.t > 1.0) & (r.t < 1.5)
    after = r.t > 1.75
    assert np.max(np.abs(tension[before] - 40.0)) < 8.0
    assert np.max(np.abs(tension[after] - 140.0)) < 8.0
    # speed through the step: the estimate follows the real acceleration, no lag-filter delay
    speed = np.array([o.cable_speed_mps for o in out])
    assert np.sqrt(np.mean((speed[r.t > 0.5] - r.speed_mps[r.t > 0.5]) ** 2)) < 0.01


def test_voltage_step_speed_error_small_without_voltage_measurement():
    # encoder and current only (voltage unused): still tracks a voltage reversal
    r = simulate(4.0, lambda t: 12.0 if t < 2 else -12.0, lambda t: 60.0, omega0=300.0)
    out = run(make_estimator('kalman', voltage_noise_v=0.0), r.samples)
    speed = np.array([o.cable_speed_mps for o in out])
    sel = r.t > 0.5
    assert np.sqrt(np.mean((speed[sel] - r.speed_mps[sel]) ** 2)) < 0.02


def _synthetic_stream(n, seed):
    """n encoder samples of a sinusoidal speed profile with irregular, dropped, repeated and late events."""
    rng = np.random.default_rng(seed)
    samples, t = [], 0.0
    prev = None
    m = THESIS_WINCH.main
    for _ in range(n):
        u = rng.random()
        if prev is not None and u < 0.05:  # a repeated event (same device time and count)
            samples.append(dataclasses.replace(prev, t_s=prev.t_s + 0.002))
            continue
        t += rng.uniform(0.008, 0.012) * (4 if u > 0.97 else 1)  # sometimes missing events
        omega = 300.0 * math.sin(0.2 * t) + 50.0 * math.sin(3.0 * t)
        theta = 1500.0 * (1 - math.cos(0.2 * t)) + 50.0 / 3.0 * (1 - math.cos(3.0 * t))
        omega_dot = 60.0 * math.cos(0.2 * t) + 150.0 * math.cos(3.0 * t)
        tension = 80.0 + 40.0 * math.sin(0.5 * t)
        i = (m.inertia_kgm2 * omega_dot - tension / K + m.friction_nms_per_rad * omega) / m.k_t_nm_per_a
        v = m.resistance_ohm * i + m.k_e_vs_per_rad * omega
        late = rng.uniform(0.01, 0.05) if 0.90 < u <= 0.93 else 0.0  # received late
        s = SensorSample(t + late, math.floor(theta / (2 * math.pi) * COUNTS_PER_REV), t,
                         i + float(rng.normal(0, 0.3)), 0.0, 24.0, v, 0.0)
        samples.append(s)
        prev = s
    samples.sort(key=lambda s: s.t_s)
    return samples


def test_covariance_stays_symmetric_positive_definite_over_100000_steps():
    est = KalmanEstimator()
    worst = math.inf
    for j, s in enumerate(_synthetic_stream(100_000, seed=7)):
        out = est.update(s)
        p = est.P
        assert np.array_equal(p, p.T)
        if j % 10 == 0:
            worst = min(worst, float(np.linalg.eigvalsh(p)[0]))
            assert worst > 0.0, f'covariance lost positive definiteness at step {j}'
        assert math.isfinite(out.cable_speed_mps) and math.isfinite(out.tension_n)
    np.linalg.cholesky(est.P)
    assert est.stats['encoder_updates'] > 80_000
    assert est.stats['encoder_repeats'] > 1000 and est.stats['encoder_late'] + est.stats['encoder_updates'] > 0


def _errors(samples, **settings):
    est = make_estimator('kalman', **settings)
    err_v, err_t = [], []
    for s in samples:
        out = est.update(s)
        t = s.t_s
        # truth at the sample time from the same closed forms as the stream
        omega = 300.0 * math.sin(0.2 * t) + 50.0 * math.sin(3.0 * t)
        err_v.append(out.motor_speed_radps - omega)
        err_t.append(out.tension_n - (80.0 + 40.0 * math.sin(0.5 * t)))
    return est, np.array(err_v[200:]), np.array(err_t[200:])


@pytest.mark.parametrize('voltage_noise_v', [1.0, 0.0])  # with and without the voltage measurement
def test_dropped_duplicated_and_late_events_do_not_make_it_diverge(voltage_noise_v):
    clean = _synthetic_stream(6000, seed=5)
    est, ev, et = _errors(clean, voltage_noise_v=voltage_noise_v)
    assert np.sqrt(np.mean(ev ** 2)) < 2.0      # rad/s (~0.012 m/s of cable)
    assert np.sqrt(np.mean(et ** 2)) < 6.0      # N
    assert est.stats['encoder_repeats'] > 100 and est.stats['encoder_late'] > 50
    # drop every other event for 20 s, then none for 5 s (a re-initialisation): still bounded
    thinned = [s for j, s in enumerate(clean) if not (1000 < j < 3000 and j % 2) and not (4000 < j < 4500)]
    est2, ev2, et2 = _errors(thinned, voltage_noise_v=voltage_noise_v)
    assert np.sqrt(np.mean(ev2 ** 2)) < 4.0
    assert np.max(np.abs(ev2[-500:])) < 10.0
    assert np.sqrt(np.mean(et2 ** 2)) < 10.0


def test_events_older_than_max_late_are_dropped_and_a_count_jump_reinitialises():
    r = simulate(2.0, lambda t: 12.0, lambda t: 80.0, omega0=400.0)
    est = KalmanEstimator(max_late_s=0.05)
    for s in r.samples[:100]:
        est.update(s)
    old = r.samples[20]
    est.update(dataclasses.replace(old, t_s=r.samples[99].t_s + 0.001))
    assert est.stats['encoder_dropped_late'] == 1
    jump = 10_000_000
    for s in r.samples[100:]:
        out = est.update(dataclasses.replace(s, encoder_count=s.encoder_count + jump))
    assert est.stats['reinits'] >= 1
    assert abs(out.cable_speed_mps - r.speed_mps[-1]) < 0.02
    assert out.cable_length_m == pytest.approx(r.length_m[-1] + jump * 2 * math.pi / COUNTS_PER_REV / K, abs=0.01)


def test_events_delivered_in_batches_are_run_on_their_own_times():
    # as a 50 Hz loop (the batch runner) delivers them: two or three events per period, all received at the
    # period's end with that moment's currents; the filter must use the events' device times
    r = simulate(4.0, lambda t: 12.0, lambda t: 60.0 + 30.0 * math.sin(4.0 * t), omega0=400.0)
    batched = []
    for s in r.samples:
        t_end = math.ceil(s.t_s / 0.02 - 1e-9) * 0.02
        batched.append(dataclasses.replace(s, t_s=t_end))
    est = KalmanEstimator()
    out = run(est, batched)
    sel = r.t > 1.0
    t_end = np.array([s.t_s for s in batched])
    true_v = np.interp(t_end, r.t, r.speed_mps)
    speed = np.array([o.cable_speed_mps for o in out])
    assert np.sqrt(np.mean((speed[sel] - true_v[sel]) ** 2)) < 0.01
    assert est.stats['encoder_rejected'] <= 3 and est.stats['reinits'] == 0
    tension = np.array([o.tension_n for o in out])
    true_t = 60.0 + 30.0 * np.sin(4.0 * t_end)
    assert np.sqrt(np.mean((tension[sel] - true_t[sel]) ** 2)) < 8.0
