"""The driver node's field-day services over DDS (issue 19, items 2 and 5 and their acceptance): trip limits
that only tighten while active, and set_cable_length with the sim, the estimator and a driver restart."""
import os
import signal
import sys

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

sys.path.insert(0, os.path.dirname(__file__))

from seam import FakeSeam  # noqa: E402
from test_driver_integration import driver_status  # noqa: E402

from kite_common.timeutil import stamp_to_s  # noqa: E402
from kite_interfaces.msg import WinchSensors, WinchState  # noqa: E402
from kite_interfaces.srv import SetCableLength  # noqa: E402
from kite_winch_driver import cable_store  # noqa: E402
from kite_winch_driver.cable_reference import counts_per_m  # noqa: E402

from helpers.procs import start_node  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

pytestmark = pytest.mark.integration
SIM_PARAMS = ('-p', f'mavlink_url:=udpout:127.0.0.1:{15000 + os.getpid() % 1000}')


@pytest.fixture
def watcher():
    w = Watcher('field_driver_watcher')
    w.subscribe(WinchSensors, '/winch/sensors', keep=3000)
    w.subscribe(WinchState, '/winch/state', keep=3000)
    w.subscribe(DiagnosticArray, '/diagnostics', keep=300)
    yield w
    w.close()


def set_param(w, name, value):
    if isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    req = SetParameters.Request(parameters=[Parameter(name=name, value=v)])
    return w.call(SetParameters, '/winch_driver/set_parameters', req, 10.0).results[0]


def test_limits_only_tighten_while_active_and_loosening_shows_until_the_profile_is_back(watcher):
    w = watcher
    proc = start_node('kite_winch_driver', 'winch_driver')
    FakeSeam(w)
    try:
        assert w.wait_for_node('winch_driver', 20.0), proc.output()
        assert w.wait_for_message('/winch/sensors', 20.0), proc.output()
        for name, value in (('battery_min_v', 0.0), ('main_peak_current_a', 50.0), ('encoder_stale_current_a', 29.0),
                            ('storage_unloaded_current_a', 0.0), ('watchdog_timeout_s', 5.0),
                            ('watchdog_timeout_s', 0.3)):
            r = set_param(w, name, value)
            print(f'{name} {value}: refused: {r.reason}')
            assert not r.successful and name in r.reason and repr(value) in r.reason, r.reason
            if value == 5.0:      # out of range: rclpy's descriptor check answers first, naming the range
                assert 'out of range' in r.reason and '0.5' in r.reason, r.reason
            else:
                assert 'refused while the driver is active' in r.reason and 'loosens' in r.reason
        r = set_param(w, 'battery_min_v', 'fast')       # a wrong type: refused by name, never compared
        assert not r.successful and "'battery_min_v' = 'fast' has type str" in r.reason and '[0, 30]' in r.reason
        r = set_param(w, 'main_peak_current_a', 25.0)
        assert r.successful, r.reason
        assert proc.alive()
        assert w.call(ChangeState, '/winch_driver/change_state', ChangeState.Request(
            transition=Transition(id=Transition.TRANSITION_DEACTIVATE)), 15.0).success
        assert set_param(w, 'battery_min_v', 10.0).successful                     # inactive: loosening allowed
        assert w.wait_for(lambda: driver_status(w, lambda s: 'limits differ from the profile: battery_min_v 10.0 '
                                                             '(profile 18.0)' in s.message) is not None, 10.0)
        assert set_param(w, 'battery_min_v', 18.0).successful
        assert w.wait_for(lambda: driver_status(w, lambda s: any(kv.key == 'limits' and kv.value == 'as the profile'
                                                                 for kv in s.values)) is not None, 10.0)
        assert 'refused: ' in proc.output() and proc.alive()
    finally:
        proc.stop()


def state_length(w, after_s):
    m = w.wait_for_message('/winch/state', 0.0, lambda m: stamp_to_s(m.header.stamp) >= after_s)
    return None if m is None else m.cable_length_m


def test_set_cable_length_moves_the_state_at_once_and_a_restarted_driver_resumes_unverified(watcher, tmp_path):
    w = watcher
    store = str(tmp_path / 'cable.json')
    sim = start_node('kite_sim', 'sim', *SIM_PARAMS)
    est = start_node('kite_control', 'estimator')
    driver = start_node('kite_winch_driver', 'winch_driver', '-p', f'cable.store_path:={store}')
    procs = [sim, est, driver]
    try:
        assert w.wait_for_message('/winch/state', 60.0), driver.output()[-2000:]
        import time
        t_call = time.time()
        r = w.call(SetCableLength, '/winch_driver/set_cable_length', SetCableLength.Request(length_m=50.0,
                                                                                          origin='test'), 10.0)
        assert r.success and abs(r.length_m - 50.0) < 1e-3, r.message
        got = w.wait_for_message('/winch/state', 10.0, lambda m: stamp_to_s(m.header.stamp) >= t_call
                                 and abs(m.cable_length_m - 50.0) < 0.05)
        assert got is not None, [m.cable_length_m for m in w.messages['/winch/state'][-5:]]
        print(f'set_cable_length 50 m: /winch/state at {got.cable_length_m:.3f} m '
              f'{(stamp_to_s(got.header.stamp) - t_call) * 1000:.0f} ms after the call')
        after_set = w.wait_for_message('/winch/sensors', 10.0, lambda m: stamp_to_s(m.header.stamp) >= t_call)
        assert after_set is not None and not after_set.cable_length_unverified
        driver.signal(signal.SIGKILL)                  # the driver dies (the store was written by its thread)
        driver.wait(5.0)
        rec = cable_store.load(store)
        stored_m = rec['length_m']                    # the glider keeps pulling while no driver runs: the truth drifts
        per_m = counts_per_m(rec['gear_ratio'], rec['capstan_radius_m'], rec['counts_per_rev'])
        assert abs(stored_m - 50.0) < 2.0, stored_m
        t_restart = time.time()
        driver = start_node('kite_winch_driver', 'winch_driver', '-p', f'cable.store_path:={store}')
        procs.append(driver)
        back = w.wait_for_message('/winch/sensors', 60.0, lambda m: stamp_to_s(m.header.stamp) >= t_restart
                                  and m.cable_length_unverified and m.encoder_events > 0)
        assert back is not None, driver.output()[-2000:]
        assert abs(back.encoder_count / per_m - stored_m) < 0.5, (back.encoder_count, stored_m)  # not reset
        resumed = w.wait_for_message('/winch/state', 10.0, lambda m: stamp_to_s(m.header.stamp) >= t_restart + 0.5
                                     and m.cable_length_unverified)
        assert resumed is not None, [m.cable_length_m for m in w.messages['/winch/state'][-5:]]
        assert abs(resumed.cable_length_m - stored_m) < 0.5, (resumed.cable_length_m, stored_m)   # resumed, not reset
        assert 'cable length restored from' in driver.output() and 'UNVERIFIED' in driver.output()
        assert w.wait_for(lambda: driver_status(w, lambda s: any(kv.key == 'cable_length_unverified' and kv.value ==
                                                                 'True' for kv in s.values)) is not None, 10.0)
        r = w.call(SetCableLength, '/winch_driver/set_cable_length', SetCableLength.Request(confirm=True,
                                                                                          origin='test'), 10.0)
        assert r.success and 'confirmed' in r.message
        t_ok = time.time()
        assert w.wait_for_message('/winch/sensors', 5.0, lambda m: stamp_to_s(m.header.stamp) > t_ok
                                  and not m.cable_length_unverified)
        assert w.wait_for_message('/winch/state', 5.0, lambda m: stamp_to_s(m.header.stamp) > t_ok
                                  and not m.cable_length_unverified)
    finally:
        for p in reversed(procs):
            p.stop()
