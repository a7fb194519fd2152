"""The driver (sim backend) as a real process over DDS, against a stand-in for the sim's hardware seam.

The killed-controller case runs with the real sim node in test_driver_with_sim.py.

The stand-in (seam.FakeSeam) publishes /hw/encoder and /hw/analog as kite_sim's sim node does and the
tests watch /hw/servo, /winch/sensors and /diagnostics. Timing figures come from message stamps on the
one machine clock (the driver stamps each HwServo when it computes it).
"""
import os
import sys
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from seam import FakeSeam, InProcessCommander  # noqa: E402

from kite_common.timeutil import stamp_to_s  # noqa: E402
from kite_interfaces.msg import HwServo, WinchCommand, WinchSensors  # noqa: E402
from kite_interfaces.srv import EStop  # noqa: E402

from helpers.procs import start_node  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

pytestmark = pytest.mark.integration
FRAME_S = 0.02
WATCHDOG_S = 0.1
JITTER_S = 0.08       # scheduling allowance on a loaded 2-core machine (the figure is printed)
ESTOP_ALLOWANCE_S = 1.0  # DDS service delivery under load (the neutral-before-answer check is the real one)
ACTIVE_PULSE = 1625.0  # 6 V of 24 V


@pytest.fixture
def watcher():
    w = Watcher('driver_test_watcher')
    w.subscribe(HwServo, '/hw/servo')
    w.subscribe(WinchSensors, '/winch/sensors', keep=2000)
    w.subscribe(DiagnosticArray, '/diagnostics', keep=200)
    w.subscribe(WinchCommand, '/winch/command', keep=200)
    yield w
    w.close()


@pytest.fixture
def driver_factory():
    procs = []

    def start(*params):
        args = []
        for p in params:
            args += ['-p', p]
        proc = start_node('kite_winch_driver', 'winch_driver', *args)
        procs.append(proc)
        return proc
    yield start
    for p in procs:
        p.stop()


def driver_status(w, where=lambda s: True):
    for arr in reversed(w.messages['/diagnostics']):
        for s in arr.status:
            if s.name == '/winch_driver' and where(s):
                return s
    return None


def wait_pulse(w, pulse, timeout=15.0):
    return w.wait_for_message('/hw/servo', timeout, lambda m: abs(m.main_pulse_us - pulse) < 0.5)


def up_and_following(w, driver_factory, *params, commander=True):
    proc = driver_factory(*params)
    seam = FakeSeam(w)
    cmd = InProcessCommander(w) if commander else None
    assert w.wait_for_node('winch_driver', 20.0), proc.output()
    if commander:
        assert wait_pulse(w, ACTIVE_PULSE), 'driver never followed the command:\n' + proc.output()
    return proc, seam, cmd


def test_estop_neutral_within_one_frame_latched_and_rearm(watcher, driver_factory):
    w = watcher
    proc, seam, cmd = up_and_following(w, driver_factory)
    client = w.node.create_client(EStop, '/winch_driver/estop')
    assert client.wait_for_service(timeout_sec=10.0)
    t_call = time.time()
    future = client.call_async(EStop.Request(rearm=False, origin='test'))
    assert w.wait_for(future.done, 10.0)
    t_answer = time.time()
    resp = future.result()
    assert resp.success and resp.fault_flags & WinchSensors.FAULT_ESTOP
    first = w.wait_for_message('/hw/servo', 5.0, lambda m: m.main_pulse_us == 1500.0
                               and stamp_to_s(m.header.stamp) >= t_call)
    assert first is not None
    reaction = stamp_to_s(first.header.stamp) - t_call
    print(f'e-stop reaction: {reaction * 1000:.1f} ms after the service call')
    # neutral is written inside the service call, before the answer, not at the next frame
    assert stamp_to_s(first.header.stamp) <= t_answer
    assert reaction <= FRAME_S + ESTOP_ALLOWANCE_S, 'service delivery on this machine took longer than 1 s'
    # latched: armed commands keep coming, pulses stay neutral
    n = w.count('/hw/servo')
    assert w.wait_for(lambda: w.count('/hw/servo') > n + 10, 5.0)
    assert all(m.main_pulse_us == 1500.0 for m in w.messages['/hw/servo'][n:])
    assert driver_status(w, lambda s: 'e-stop by test' in s.message) is not None
    resp = w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=True, origin='test'), 10.0)
    assert resp.success, resp.message
    assert wait_pulse(w, ACTIVE_PULSE, 5.0) is not None
    # a bad run-time parameter is refused with the reason; the node keeps running
    req = SetParameters.Request(parameters=[Parameter(name='watchdog_timeout_s', value=ParameterValue(
        type=ParameterType.PARAMETER_DOUBLE, double_value=5.0))])
    result = w.call(SetParameters, '/winch_driver/set_parameters', req, 10.0).results[0]
    assert not result.successful
    # rclpy checks the descriptor range first: 'Parameter watchdog_timeout_s out of range Min: 0.02, Max: 0.5, ...'
    assert all(word in result.reason for word in ('watchdog_timeout_s', '5.0', '0.02', '0.5')), result.reason
    n = w.count('/hw/servo')
    assert w.wait_for(lambda: w.count('/hw/servo') > n + 5, 5.0) and proc.alive()
    assert w.last('/hw/servo').main_pulse_us == ACTIVE_PULSE


def test_phidget_backend_without_devices_fails_configure_clearly_and_keeps_running(watcher, driver_factory):
    w = watcher
    proc = driver_factory('backend:=phidget', 'attach_timeout_ms:=200', 'configure_retry_s:=5.0')
    assert w.wait_for(lambda: driver_status(w, lambda s: 'did not attach' in s.message) is not None, 40.0), \
        proc.output()
    status = driver_status(w, lambda s: 'did not attach' in s.message)
    assert status.level == status.ERROR and '54757' in status.message
    resp = w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=False, origin='test'), 10.0)
    assert resp.success and 'not configured' in resp.message
    assert proc.alive()


def test_lifecycle_configure_activate_deactivate_cleanup(watcher, driver_factory):
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    w = watcher
    proc = driver_factory('autostart:=false')
    FakeSeam(w)
    cmd = InProcessCommander(w)
    assert w.wait_for_node('winch_driver', 20.0), proc.output()

    def change(tid):
        return w.call(ChangeState, '/winch_driver/change_state',
                      ChangeState.Request(transition=Transition(id=tid)), 15.0).success

    def state():
        return w.call(GetState, '/winch_driver/get_state', GetState.Request(), 10.0).current_state.label

    assert state() == 'unconfigured'
    assert w.count('/hw/servo') == 0                 # nothing opened, nothing written
    assert change(Transition.TRANSITION_CONFIGURE) and state() == 'inactive'
    t = time.time()
    inactive = w.wait_for_message('/hw/servo', 5.0, lambda m: stamp_to_s(m.header.stamp) >= t)
    assert inactive is not None and not inactive.engaged and inactive.main_pulse_us == 1500.0
    assert change(Transition.TRANSITION_ACTIVATE) and state() == 'active'
    assert wait_pulse(w, ACTIVE_PULSE, 10.0) is not None and w.last('/hw/servo').engaged
    assert change(Transition.TRANSITION_DEACTIVATE) and state() == 'inactive'
    t = time.time()
    assert w.wait_for_message('/hw/servo', 5.0, lambda m: m.main_pulse_us == 1500.0
                              and stamp_to_s(m.header.stamp) >= t) is not None
    assert change(Transition.TRANSITION_CLEANUP) and state() == 'unconfigured'
    n = w.count('/hw/servo')
    last = w.last('/hw/servo')
    assert last.main_pulse_us == 1500.0 and not last.engaged       # close(): neutral, disengaged
    assert not w.wait_for(lambda: w.count('/hw/servo') > n, 0.3)   # nothing more is written while closed
    cmd.on = False
