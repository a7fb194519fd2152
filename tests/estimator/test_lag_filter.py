"""The lag filter and lag differentiator against the analytic responses of 1/(tau s+1) and s/(tau s+1)."""
import math

import numpy as np
import pytest

from kite_control.estimation.lag_filter import LagDifferentiator, LagFilter


def irregular_times(n=400, seed=3):
    rng = np.random.default_rng(seed)
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.002, 0.015, n))])


def test_step_response_zero_hold_is_exact_on_irregular_samples():
    tau = 0.07
    f = LagFilter(tau, hold='zero')
    t = irregular_times()
    f.update(0.0, 0.0)
    # the step arrives with the sample at t[1]; zero hold means it acted since t[0]
    for k in range(1, t.size):
        y = f.update(1.0, t[k] - t[k - 1])
        assert y == pytest.approx(1.0 - math.exp(-(t[k] - t[0]) / tau), abs=1e-12)


def test_ramp_response_linear_hold_is_exact():
    tau, rate = 0.05, 2.5
    f = LagFilter(tau)
    t = irregular_times()
    f.update(0.0, 0.0)
    for k in range(1, t.size):
        y = f.update(rate * t[k], t[k] - t[k - 1])
        assert y == pytest.approx(rate * (t[k] - tau * (1.0 - math.exp(-t[k] / tau))), abs=1e-12)
    # steady state: the output lags the ramp by exactly tau
    assert rate * t[-1] - y == pytest.approx(rate * tau, rel=1e-9)


def test_lag_differentiator_of_a_ramp_approaches_the_slope_with_the_lag_response():
    tau, rate = 0.04, -1.7
    d = LagDifferentiator(tau)
    t = irregular_times()
    d.update(0.0, 0.0)
    for k in range(1, t.size):
        out = d.update(rate * t[k], t[k] - t[k - 1])
        assert out == pytest.approx(rate * (1.0 - math.exp(-t[k] / tau)), abs=1e-10)


def test_lag_differentiator_of_a_step_is_the_decaying_impulse():
    tau = 0.1
    d = LagDifferentiator(tau, hold='zero')
    t = irregular_times()
    d.update(0.0, 0.0)
    for k in range(1, t.size):
        out = d.update(3.0, t[k] - t[k - 1])
        assert out == pytest.approx(3.0 / tau * math.exp(-(t[k] - t[0]) / tau), abs=1e-10)


def test_first_sample_initialises_and_zero_dt_holds():
    f = LagFilter(0.1)
    assert f.update(5.0, 0.0) == 5.0
    assert f.update(9.0, 0.0) == 5.0  # a repeated time does not move the output
    assert f.update(9.0, 0.05) != 5.0


@pytest.mark.parametrize('tau', [0.0, -1.0, float('nan')])
def test_bad_time_constant_is_refused(tau):
    with pytest.raises(ValueError, match='tau_s'):
        LagFilter(tau)
