"""kite calibrate's maths and file, kite up's loading of it, kite preflight's checks and the console's
checklist gate, as plain Python (issue 19, items 3, 6 and 7)."""
import math
import os
from datetime import datetime, timedelta, timezone

import pytest

from kite_common.yamlfile import ConfigError
from kite_control.console import field
from kite_control.console.commands import parse_command
from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_tools.bringup import calibration_overlay
from kite_tools.bringup.options import apply_options
from kite_tools.bringup.profile import load_profile
from kite_tools.fieldday import calibration as cal
from kite_tools.fieldday import preflight as pf

SIM_PROFILE = os.path.join(os.path.dirname(__file__), '..', '..', 'src', 'kite_control', 'config', 'profiles',
                           'sim.yaml')


def hold(main_a=0.8, storage_a=-0.5, battery_v=24.0, std_a=0.25, drift_a=0.0, counts=0, n=375):
    r, v = ratio_from_1122_current, sensor_v_from_1135_voltage
    return cal.Hold(n, counts, r(main_a), std_a * 0.0132, r(storage_a), std_a * 0.0132, v(battery_v), 0.005 * 0.0681,
                    drift_a * 0.0132, 0.0, 0.0)


def test_zeros_and_gains_from_holds_remove_an_offset_and_a_three_percent_gain_error():
    z = cal.zeros(hold())
    assert z == {'calibration.main_current_zero_a': pytest.approx(0.8, abs=1e-3),
                 'calibration.storage_current_zero_a': pytest.approx(-0.5, abs=1e-3)}
    true_a = 1.41
    g = cal.current_gain(hold(main_a=1.03 * true_a + 0.8), 'main', z['calibration.main_current_zero_a'], true_a)
    assert g == pytest.approx(1 / 1.03, rel=1e-3)
    assert cal.battery_gain(hold(battery_v=24.72), 24.0) == pytest.approx(24.0 / 24.72, rel=1e-4)


@pytest.mark.parametrize('h,why', [(hold(std_a=0.9), 'not steady'), (hold(drift_a=0.5), 'drifting'),
                                   (hold(counts=500), 'the motor turned'), (hold(n=10), 'only 10 analog readings'),
                                   (hold(main_a=7.0), 'a fault rather than an offset')])
def test_a_hold_that_is_not_steady_is_refused_with_the_reason(h, why):
    with pytest.raises(cal.CalibrationError, match=why):
        cal.zeros(h)


def test_a_gain_far_from_one_or_from_too_little_current_is_refused():
    with pytest.raises(cal.CalibrationError, match='beyond 1'):
        cal.battery_gain(hold(battery_v=24.0), 12.0)
    with pytest.raises(cal.CalibrationError, match='too little'):
        cal.current_gain(hold(main_a=1.0), 'main', 0.8, 0.2)


def test_the_file_is_written_beside_the_profile_and_kite_up_loads_it_for_the_driver(tmp_path):
    profile = tmp_path / 'day.yaml'
    profile.write_text(open(SIM_PROFILE).read())
    path = cal.path_for(str(profile))
    assert path == str(tmp_path / 'day.calibration.yaml')
    values = {'calibration.main_current_zero_a': 0.8, 'calibration.main_current_gain': 0.971}
    cal.write(path, cal.document(values, str(profile), 'sim', {'zero': {'readings': 375}}, {}))
    p = load_profile(str(profile))
    assert p.calibration_path == path
    assert p.node('winch_driver').parameters['calibration.main_current_zero_a'] == 0.8
    q = apply_options(p, sets=['winch_driver.calibration.main_current_gain=1.0'])       # --set still wins
    assert q.node('winch_driver').parameters['calibration.main_current_gain'] == 1.0
    assert cal.age_days(cal.read(path)) < 0.01


def test_a_bad_calibration_file_is_refused_naming_the_file_and_key(tmp_path):
    profile = tmp_path / 'day.yaml'
    profile.write_text(open(SIM_PROFILE).read())
    (tmp_path / 'day.calibration.yaml').write_text('winch_driver:\n  calibration.main_current_gain: 3.0\n')
    with pytest.raises(ConfigError, match=r"day.calibration.yaml: key 'winch_driver.calibration.main_current_gain'"):
        load_profile(str(profile))
    (tmp_path / 'day.calibration.yaml').write_text('winch_driver:\n  battery_min_v: 0.0\n')
    with pytest.raises(ConfigError, match='unknown key'):
        load_profile(str(profile))
    named = tmp_path / 'other.yaml'
    named.write_text(open(SIM_PROFILE).read() + 'calibration: missing.calibration.yaml\n')
    with pytest.raises(ConfigError, match='does not exist'):
        load_profile(str(named))
    assert calibration_overlay.load(str(profile), 'none') == ('', {})


def facts(**over):
    values = {'faults': 'NOT_ARMED', 'device.seam': 'sim seam', 'hardware_failsafe': 'on: 150 ms',
              'cable_length_m': '30.00', 'cable_length_unverified': 'False', 'cable_length_store': 'kept in x',
              'limits': 'as the profile'}
    values.update(over.pop('values', {}))
    f = pf.Facts(profile_path='field.yaml', backend='phidget', driver_state='active',
                 driver_diag={'level': 0, 'message': 'ok', 'values': values},
                 neutral={'main_current_mean_a': 0.02, 'storage_current_mean_a': -0.01, 'battery_voltage_mean_v': 25.2,
                          'main_ratio_mean': 0.5, 'storage_ratio_mean': 0.5, 'readings': 125},
                 sensors={'main_current_a': 0.0}, params={'battery_min_v': 18.0, 'battery_rearm_margin_v': 1.0,
                                                          'calibration.main_current_zero_a': 0.8},
                 jog={'success': True, 'message': 'main drive pays out for + volts'}, operator_saw_payout=True,
                 calibration_path='field.calibration.yaml',
                 calibration={'calibrated_at': datetime.now(timezone.utc).isoformat(),
                              'winch_driver': {'calibration.main_current_zero_a': 0.8}},
                 link={'connected': True, 'fcu_url': '/dev/ttyUSB0,57600', 'last_heartbeat_age_s': 0.3},
                 glider={'latitude_deg': -37.47, 'longitude_deg': 144.68}, disk_free_b=50 * pf.GIB,
                 env={'ROS_DOMAIN_ID': '42', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    for k, v in over.items():
        setattr(f, k, v)
    return f


def status_of(checks, name):
    return next(c for c in checks if c.name == name)


def test_a_good_field_day_passes_every_check():
    checks = pf.run_checks(facts())
    assert [c.name for c in checks if c.status != pf.PASS] == [] and pf.exit_code(checks) == 0
    assert 'PASS' in pf.table(checks) and pf.report(checks, facts())['passed']


@pytest.mark.parametrize('over,name,status,words', [
    ({'jog': {'success': False, 'message': 'encoder counts down ...: set polarity.encoder_reversed'}},
     'polarity jog', pf.FAIL, 'encoder_reversed'),
    ({'jog': None, 'jog_skipped': '--no-jog'}, 'polarity jog', pf.FAIL, '--no-jog'),
    ({'operator_saw_payout': False}, 'polarity jog', pf.FAIL, 'reel-in way'),
    ({'values': {'hardware_failsafe': 'OFF: refuses RCServo.enableFailsafe'}}, 'hardware failsafe', pf.FAIL,
     'refuses'),
    ({'calibration': None}, 'calibration', pf.FAIL, 'datasheet'),
    ({'params': {'calibration.main_current_zero_a': 0.0}}, 'calibration', pf.FAIL, 'other values'),
    ({'values': {'cable_length_unverified': 'True'}}, 'cable length', pf.FAIL, 'not confirmed'),
    ({'values': {'cable_length_m': 'unknown (no encoder position yet)'}}, 'cable length', pf.WARN, 'kite cable'),
    ({'link': {'connected': False, 'fcu_url': 'x'}}, 'autopilot heartbeat', pf.FAIL, 'no heartbeat'),
    ({'glider': {'latitude_deg': 0.0, 'longitude_deg': 0.0}}, 'GPS', pf.FAIL, 'no position'),
    ({'disk_free_b': pf.GIB // 4}, 'disk for the recording', pf.FAIL, 'GiB free'),
    ({'env': {'ROS_DOMAIN_ID': '', 'ROS_AUTOMATIC_DISCOVERY_RANGE': ''}}, 'ROS domain', pf.WARN, 'unset'),
    ({'values': {'limits': 'limits differ from the profile: battery_min_v 10.0'}}, 'trip limits', pf.WARN, '10.0'),
    ({'driver_state': 'inactive'}, 'winch driver', pf.FAIL, 'inactive'),
    ({'values': {'faults': 'ENCODER_STALE,NOT_ARMED'}}, 'winch driver', pf.FAIL, 'latched'),
    ({'neutral': {'main_current_mean_a': 0.8, 'storage_current_mean_a': 0.0, 'battery_voltage_mean_v': 25.0,
                  'main_ratio_mean': 0.51, 'storage_ratio_mean': 0.5, 'readings': 125}},
     'main current at neutral', pf.FAIL, 'kite calibrate'),
    ({'neutral': {'main_current_mean_a': 0.0, 'storage_current_mean_a': 0.0, 'battery_voltage_mean_v': 18.5,
                  'main_ratio_mean': 0.5, 'storage_ratio_mean': 0.5, 'readings': 125}}, 'battery', pf.FAIL, 'charge'),
])
def test_each_problem_is_named_with_its_fix(over, name, status, words):
    checks = pf.run_checks(facts(**over))
    c = status_of(checks, name)
    assert c.status == status and words in (c.reason + c.fix), c
    assert pf.exit_code(checks) == (1 if status == pf.FAIL else 0)


def test_on_the_simulator_what_the_simulator_stands_in_for_is_a_warning():
    f = facts(backend='sim', calibration=None, jog=None, jog_skipped='--no-jog',
              values={'hardware_failsafe': "sim: the sim node's pulse timeout"})
    checks = pf.run_checks(f)
    assert status_of(checks, 'calibration').status == pf.WARN and status_of(checks, 'polarity jog').status == pf.WARN
    assert status_of(checks, 'hardware failsafe').status == pf.PASS and pf.exit_code(checks) == 0


def test_the_console_blocks_launch_without_a_passed_recent_checklist(tmp_path):
    path = str(tmp_path / 'preflight.json')
    missing = field.load_report(path)
    assert not missing['found'] and 'run kite preflight' in field.launch_block(missing, True, 1800)
    assert field.launch_block(missing, False, 1800) is None                  # the sim profile: not required
    f = facts()
    with open(path, 'w') as fh:
        fh.write(pf.dumps(pf.report(pf.run_checks(f), f)))
    assert field.launch_block(field.load_report(path), True, 1800) is None
    f = facts(jog={'success': False, 'message': 'set polarity.encoder_reversed'})
    with open(path, 'w') as fh:
        fh.write(pf.dumps(pf.report(pf.run_checks(f), f)))
    assert 'FAILs: polarity jog' in field.launch_block(field.load_report(path), True, 1800)
    old = field.load_report(path, now_s=datetime.now(timezone.utc).timestamp() + timedelta(hours=2).total_seconds())
    assert 'min old' in field.launch_block({**old, 'checks': []}, True, 1800)


def test_the_console_parses_set_cable_length_and_reads_the_driver_cable_state():
    c, why = parse_command('{"cmd": "set_cable_length", "length_m": 30.5}')
    assert why is None and c.args == {'confirm': False, 'length_m': 30.5} and c.target == 'winch_driver'
    c, why = parse_command('{"cmd": "set_cable_length", "confirm": true}')
    assert c.args['confirm'] is True
    for bad in ('{"cmd": "set_cable_length"}', '{"cmd": "set_cable_length", "length_m": "x"}'):
        assert parse_command(bad)[0] is None
    st = field.cable_state({'cable_length_m': '50.00', 'cable_length_unverified': 'True'})
    assert st['unverified'] and st['length_m'] == '50.00'
    assert not math.isnan(float(st['length_m']))
