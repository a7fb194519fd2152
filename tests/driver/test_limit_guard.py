"""Limits that only tighten while the driver is active (kite_winch_driver.limit_guard): issue 19, item 2."""
import pytest

from kite_winch_driver import limit_guard as G
from kite_winch_driver.driver_params import DRIVER_PARAMS

DEFAULTS = {p.name: p.default for p in DRIVER_PARAMS}


@pytest.mark.parametrize('name,value,why', [
    ('battery_min_v', 0.0, 'smaller value loosens'),
    ('main_peak_current_a', 50.0, 'larger value loosens'),
    ('encoder_stale_current_a', 29.0, 'larger value loosens'),
    ('storage_unloaded_current_a', 0.0, '0 switches the trip off'),
    ('watchdog_timeout_s', 0.3, 'larger value loosens'),
    ('storage_pulse_max_us', 1800.0, 'larger value loosens'),
    ('storage_pulse_min_us', 1200.0, 'smaller value loosens'),
    ('require_hardware_failsafe', False, None),
    ('calibration.main_current_zero_a', 5.0, 'computed with it'),
    ('polarity.encoder_reversed', True, 'computed with it'),
    ('winch.gear_ratio', 2.0, 'computed with it'),
])
def test_loosening_while_active_is_refused_naming_the_parameter_value_and_why(name, value, why):
    current = dict(DEFAULTS, require_hardware_failsafe=True)
    reason = G.refusal({name: value}, current, active=True)
    assert reason is not None and name in reason and repr(value) in reason and 'deactivate' in reason
    assert f'current {current[name]!r}' in reason or 'current true' in reason
    if why:
        assert why in reason
    assert G.refusal({name: value}, current, active=False) is None       # inactive: allowed


@pytest.mark.parametrize('name,value', [('main_peak_current_a', 25.0), ('battery_min_v', 20.0),
                                        ('watchdog_timeout_s', 0.05), ('storage_unloaded_current_a', 1.0),
                                        ('main_pulse_max_us', 1900.0), ('require_hardware_failsafe', True),
                                        ('realtime_priority', 10), ('battery_publish_period_s', 1.0)])
def test_tightening_or_a_non_limit_is_accepted_while_active(name, value):
    assert G.refusal({name: value}, DEFAULTS, active=True) is None


def test_one_loosening_refuses_the_whole_set():
    reason = G.refusal({'main_peak_current_a': 25.0, 'battery_min_v': 0.0}, DEFAULTS, active=True)
    assert 'battery_min_v' in reason and 'main_peak_current_a' not in reason


def test_every_safety_parameter_has_a_kind():
    assert G.unclassified() == []
    assert 'servo_frame_s' in G.READ_ONLY


def test_looser_than_the_profile_lists_only_loosened_limits():
    profile = G.profile_values(DEFAULTS)
    now = dict(DEFAULTS, battery_min_v=10.0, main_peak_current_a=20.0, **{'calibration.main_current_zero_a': 0.5})
    assert G.looser_than_profile(profile, now) == ['battery_min_v 10.0 (profile 18.0)']
    assert G.looser_than_profile(profile, DEFAULTS) == []


@pytest.mark.parametrize('active', [True, False])
@pytest.mark.parametrize('name,value,words', [('battery_min_v', 'fast', ('has type str', '[0, 30]')),
                                              ('watchdog_timeout_s', 5.0, ('out of range', '[0.02, 0.5]')),
                                              ('main_peak_current_a', float('nan'), ('not a number',))])
def test_a_wrong_type_or_out_of_range_value_is_refused_naming_it_and_the_range(active, name, value, words):
    reason = G.refusal({name: value}, DEFAULTS, active=active, specs=DRIVER_PARAMS)
    assert reason is not None and name in reason and all(w in reason for w in words), reason
    assert G.loosens(name, DEFAULTS[name], 'fast') is None     # never compared (no TypeError)
