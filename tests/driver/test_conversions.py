"""Conversions against the Phidget formulas, the encoder geometry and the Sabertooth R/C mapping."""
import math

import pytest

from kite_model.phidgets import (
    cable_length_from_counts,
    current_from_1122_ratio,
    ratio_from_1122_current,
    sensor_v_from_1135_voltage,
    voltage_from_1135,
)
from kite_model.rc_pulse import pulse_from_voltage, voltage_from_pulse
from kite_winch_driver.conversions import (
    MAIN_LIMITS,
    STORAGE_LIMITS,
    ChannelLimits,
    OverdriveWindow,
    limited_pulse,
    slew,
)


@pytest.mark.parametrize('ratio', [0.1, 0.25, 0.5, 0.5 + 12 * 0.0132, 0.9])
def test_1122_dc_formula(ratio):
    assert current_from_1122_ratio(ratio) == pytest.approx(ratio / 0.0132 - 37.8787, abs=1e-12)


def test_1122_zero_current_near_half_ratio_and_inverse():
    assert current_from_1122_ratio(0.5) == pytest.approx(0.0001, abs=1e-3)  # 0.5/0.0132 = 37.8788
    for amps in (-29.0, -4.0, 0.0, 12.5, 29.0):
        assert current_from_1122_ratio(ratio_from_1122_current(amps)) == pytest.approx(amps)


@pytest.mark.parametrize('volts', [0.8, 2.5, 4.134, 4.9])
def test_1135_formula(volts):
    assert voltage_from_1135(volts) == pytest.approx((volts - 2.5) / 0.0681, abs=1e-12)


def test_1135_battery_24v_and_inverse():
    assert voltage_from_1135(2.5 + 24 * 0.0681) == pytest.approx(24.0)
    assert voltage_from_1135(sensor_v_from_1135_voltage(19.2)) == pytest.approx(19.2)


def test_counts_to_cable_length():
    # one motor rev = 4096 counts = 2 pi CR / GR of cable
    gr, cr = 48 / 14, 0.021
    assert cable_length_from_counts(4096, gr, cr) == pytest.approx(2 * math.pi * cr / gr)
    assert cable_length_from_counts(-4096 * 10, 2.0, 0.022) == pytest.approx(-10 * 2 * math.pi * 0.022 / 2.0)
    assert cable_length_from_counts(1024, 2.0, 0.021, counts_per_rev=1024) == pytest.approx(math.pi * 0.021)
    with pytest.raises(ValueError, match='gear_ratio'):
        cable_length_from_counts(1, 0.0, 0.021)


def test_pulse_is_fraction_of_measured_battery():
    assert pulse_from_voltage(0.0, 24.0) == (1500.0, False)
    assert pulse_from_voltage(24.0, 24.0) == (2000.0, False)
    assert pulse_from_voltage(-12.0, 24.0) == (1250.0, False)
    # a sagging battery needs a longer pulse for the same voltage (Figure 10.17)
    p, sat = pulse_from_voltage(12.0, 20.0)
    assert p == pytest.approx(1800.0) and not sat
    assert voltage_from_pulse(p, 20.0) == pytest.approx(12.0)


def test_pulse_clamps_and_reports_saturation():
    p, sat = pulse_from_voltage(-24.0, 19.2)
    assert p == 1000.0 and sat
    p, sat = pulse_from_voltage(10.0, 24.0, 1250.0, 1750.0)
    assert p == pytest.approx(1708.333, abs=1e-3) and not sat
    p, sat = pulse_from_voltage(13.0, 24.0, 1250.0, 1750.0)
    assert p == 1750.0 and sat


def test_bad_battery_or_demand_is_a_clear_error():
    with pytest.raises(ValueError, match='battery voltage'):
        pulse_from_voltage(1.0, 0.0)
    with pytest.raises(ValueError, match='battery voltage'):
        pulse_from_voltage(1.0, float('nan'))
    with pytest.raises(ValueError, match='demand'):
        pulse_from_voltage(float('inf'), 24.0)


def test_channel_limits():
    assert MAIN_LIMITS.bounds() == (1000.0, 2000.0)
    assert STORAGE_LIMITS.bounds() == (1250.0, 1750.0)
    assert STORAGE_LIMITS.bounds(overdrive=True) == (1000.0, 2000.0)
    assert limited_pulse(-24.0, 24.0, STORAGE_LIMITS) == (1250.0, True)
    assert limited_pulse(-24.0, 24.0, STORAGE_LIMITS, overdrive=True) == (1000.0, False)
    with pytest.raises(ValueError, match='channel limits'):
        ChannelLimits(1600.0, 2000.0)
    with pytest.raises(ValueError, match='channel limits'):
        ChannelLimits(1250.0, 1750.0, 900.0, 2000.0)


def test_overdrive_window_is_bounded_logged_and_cools_down():
    w = OverdriveWindow(max_s=1.0, cooldown_s=5.0)
    assert 'opened' in w.update(0.0, True)
    assert w.open and w.update(0.5, True) is None
    assert 'used up' in w.update(1.01, True)
    assert not w.open
    assert w.update(2.0, True) is None and not w.open      # still asking: stays closed
    assert w.update(3.0, False) is None
    assert w.update(4.0, True) is None and not w.open      # within the cooldown
    assert 'opened' in w.update(6.1, True)
    assert 'back within' in w.update(6.5, False)


def test_slew():
    assert slew(1500.0, 2000.0, 50.0) == 1550.0
    assert slew(1500.0, 1480.0, 50.0) == 1480.0
    assert slew(1500.0, 1000.0, 50.0) == 1450.0
