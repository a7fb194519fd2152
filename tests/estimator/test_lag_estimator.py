"""The thesis's lag estimator on a constant-speed ramp of the cable, with the analytic lags of its cascade."""
import math

import pytest

from kite_control.estimation import make_estimator
from kite_control.estimation.base import SensorSample
from kite_control.estimation.lag_estimator import LagEstimator
from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import THESIS_WINCH


def ramp_samples(speed_mps, duration_s, current_a, period_s=0.008):
    k = THESIS_WINCH.k
    out = []
    n = int(duration_s / period_s)
    for j in range(n + 1):
        t = j * period_s
        counts = math.floor(speed_mps * t * k / (2 * math.pi) * COUNTS_PER_REV)
        out.append(SensorSample(t, counts, t, current_a, 1.0, 24.0, 10.0, 2.0))
    return out


def test_constant_speed_ramp_gives_speed_position_lag_and_winch_equation_tension():
    v, i = 1.5, -12.0
    est = LagEstimator(position_tau_s=0.02, derivative_tau_s=0.05, speed_tau_s=0.05, accel_tau_s=0.1)
    outs = [est.update(s) for s in ramp_samples(v, 3.0, i)]
    last = outs[-1]
    count_m = 2 * math.pi / COUNTS_PER_REV / THESIS_WINCH.k  # one count of cable
    assert last.cable_speed_mps == pytest.approx(v, abs=0.01)
    # the position lag filter lags a ramp by its time constant
    assert v * last.t_s - last.cable_length_m == pytest.approx(v * 0.02, abs=2 * count_m)
    assert abs(last.cable_accel_mps2) < 0.05
    w = THESIS_WINCH
    m, st, k = w.main, w.storage, w.k
    ks = w.storage_pulley_ratio / w.drum_radius_empty_m
    # eq 3.26 with zero acceleration, and the storage drum's 1 A pulling on the cable behind the capstan
    expected_t = (k * (m.friction_nms_per_rad * k * v - m.k_t_nm_per_a * i)
                  + ks * (st.friction_nms_per_rad * ks * v - st.k_t_nm_per_a * 1.0))
    assert last.tension_n == pytest.approx(expected_t, abs=0.5)
    uncoupled = LagEstimator(storage_coupled=False)
    last_u = [uncoupled.update(s) for s in ramp_samples(v, 3.0, i)][-1]
    assert last_u.tension_n == pytest.approx(k * (m.friction_nms_per_rad * k * v - m.k_t_nm_per_a * i), abs=0.5)
    assert last.valid and not outs[0].valid
    assert last.estimator == 'lag'


def test_speed_step_is_delayed_by_the_sum_of_the_time_constants():
    # a speed step from 0 to v: the output of the cascade reaches v with the lag of each stage
    v, taus = 1.0, (0.02, 0.05, 0.05)
    est = LagEstimator(position_tau_s=taus[0], derivative_tau_s=taus[1], speed_tau_s=taus[2])
    still = [SensorSample(t * 0.008, 0, t * 0.008, 0.0, 0.0, 24.0, 0.0, 0.0) for t in range(125)]
    moving = ramp_samples(v, 3.0, 0.0)
    t0 = still[-1].t_s + 0.008
    for s in still:
        est.update(s)
    out = [est.update(SensorSample(s.t_s + t0, s.encoder_count, s.t_s + t0, 0.0, 0.0, 24.0, 0.0, 0.0))
           for s in moving]
    # integral of the speed deficit (v - output) of a cascade of lags = v * sum(tau)
    deficit = sum((v - o.cable_speed_mps) * 0.008 for o in out)
    assert deficit == pytest.approx(v * sum(taus), rel=0.05)


def test_make_estimator_refuses_unknown_and_out_of_range_settings():
    with pytest.raises(ValueError, match='speed_tau_s'):
        make_estimator('lag', speed_tau_s=-1.0)
    with pytest.raises(ValueError, match='no setting'):
        make_estimator('lag', speed_tau=0.1)
    with pytest.raises(ValueError, match="'kalmann' is not known"):
        make_estimator('kalmann')
    assert make_estimator('lag', speed_tau_s=0.2).name == 'lag'
