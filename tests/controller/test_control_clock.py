"""The event-driven control period (control_clock.py)."""
import pytest

from kite_control.control.control_clock import ControlClock


def steps(clock, readings_hz, seconds, start=0.0):
    out = []
    for i in range(int(seconds * readings_hz)):
        t = start + i / readings_hz
        if clock.on_estimate(t):
            out.append(t)
    return out


@pytest.mark.parametrize('rate_hz', [50.0, 100.0])
def test_readings_at_125_hz_give_the_control_rate_on_average_and_each_step_on_a_reading(rate_hz):
    clock = ControlClock(rate_hz)
    got = steps(clock, 125.0, 10.0)
    assert len(got) == pytest.approx(10.0 * rate_hz, abs=2)
    gaps = [b - a for a, b in zip(got, got[1:], strict=False)]
    assert max(gaps) <= 1.0 / rate_hz + 1.0 / 125.0 + 1e-9     # never a reading later than its period needs


def test_a_reading_early_in_the_period_waits_for_the_next():
    clock = ControlClock(50.0)
    assert clock.on_estimate(0.0)
    assert not clock.on_estimate(0.010)
    assert clock.on_estimate(0.020)
    assert not clock.on_estimate(0.021)


def test_the_fallback_timer_steps_only_when_estimates_stop():
    clock = ControlClock(50.0)
    assert clock.on_estimate(0.0)
    assert not clock.on_timer(0.02)           # estimates drive the loop
    assert clock.on_estimate(0.02)
    assert clock.on_timer(0.02 + 0.031)       # none for 1.5 periods: the timer steps (stale reaction)
    assert not clock.on_timer(0.02 + 0.041)
    assert clock.on_timer(0.02 + 0.062)


def test_a_loop_that_fell_behind_restarts_from_now_instead_of_bursting():
    clock = ControlClock(50.0)
    assert clock.on_estimate(0.0)
    assert clock.on_estimate(1.0)             # a second without estimates
    assert not clock.on_estimate(1.001)       # no burst of catch-up steps
    assert clock.on_estimate(1.02)
