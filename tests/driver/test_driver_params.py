"""The driver's parameter table: units in names, ranges that refuse bad values, settings built from it."""
from kite_common.params import check, find, specs_from_dataclass
from kite_model.winch_settings import WinchSettings
from kite_winch_driver.driver_params import DRIVER_PARAMS, safety_settings
from kite_winch_driver.safety import SafetySettings


def defaults():
    return {p.name: p.default for p in DRIVER_PARAMS}


def test_defaults_are_the_safety_defaults():
    settings, notes = safety_settings(defaults())
    assert notes == []
    assert settings == SafetySettings()


def test_every_safety_field_is_a_parameter_and_the_winch_block_is_the_shared_one():
    names = [p.name for p in DRIVER_PARAMS]
    assert len(names) == len(set(names))
    winch = [p for p in DRIVER_PARAMS if p.name.startswith('winch.')]
    assert winch == specs_from_dataclass(WinchSettings, 'winch.')
    assert 'counts_per_rev' not in names and 'motor_k_t_nm_per_a' not in names
    v = defaults()
    v.update({'winch.counts_per_rev': 1024, 'watchdog_timeout_s': 0.2, 'main_peak_current_a': 25})
    settings, _ = safety_settings(v)
    assert settings.winch.counts_per_rev == 1024 and settings.watchdog_timeout_s == 0.2
    assert settings.main_peak_current_a == 25.0 and isinstance(settings.main_peak_current_a, float)


def test_bad_values_refused_naming_parameter_value_and_range():
    reason = check(find(DRIVER_PARAMS, 'watchdog_timeout_s'), 5.0)
    assert reason == "parameter 'watchdog_timeout_s' = 5.0 is out of range: allowed [0.02, 0.5]"
    assert 'type' in check(find(DRIVER_PARAMS, 'main_peak_current_a'), 'lots')
    assert check(find(DRIVER_PARAMS, 'backend'), 'usb') is not None
    assert check(find(DRIVER_PARAMS, 'storage_pulse_max_us'), 2100.0) is not None


def test_every_numeric_parameter_has_a_range_and_a_unit_suffix():
    units = ('_s', '_a', '_v', '_us', '_us_per_s', '_a2s', '_radps', '_ohm', '_vs_per_rad', '_nm_per_a', '_m',
             '_kgm2', '_nms_per_rad', '_counts')
    gains = ('calibration.main_current_gain', 'calibration.storage_current_gain', 'calibration.battery_voltage_gain')
    for p in DRIVER_PARAMS:
        if p.kind in (int, float):
            assert p.min is not None and p.max is not None, p.name
            assert p.name.endswith(units) or p.name in ('winch.counts_per_rev', 'winch.gear_ratio', 'current_ratio_min',
                                                        'current_ratio_max', 'realtime_priority',
                                                        'main_peak_readings') + gains, p.name


def test_inconsistent_overdrive_limits_are_widened_with_a_note():
    v = defaults()
    v['storage_overdrive_min_us'] = 1300.0          # narrower than the normal 1250
    settings, notes = safety_settings(v)
    assert settings.storage_limits.bounds(overdrive=True) == (1250.0, 2000.0)
    assert notes and 'widened' in notes[0]
