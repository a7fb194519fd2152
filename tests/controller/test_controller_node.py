"""The real controller process over DDS: set_mode accepted/refused with reasons, status, commands, params."""
import time

import pytest

from helpers.procs import start_node
from helpers.ros import Watcher

pytestmark = pytest.mark.integration


@pytest.fixture
def graph():
    from kite_interfaces.msg import ControllerStatus, GliderState, WinchCommand, WinchState
    proc = start_node('kite_control', 'controller', '-p', 'control_rate_hz:=50.0')
    w = Watcher('controller_test')
    w.subscribe(ControllerStatus, '/controller/status')
    w.subscribe(WinchCommand, '/winch/command')
    inputs = {'alt': 80.0, 'length': 250.0, 'speed': 2.0}
    state_pub = w.node.create_publisher(WinchState, '/winch/state', 10)
    glider_pub = w.node.create_publisher(GliderState, '/glider/state', 10)

    def feed():
        s = WinchState(cable_length_m=inputs['length'], cable_speed_mps=inputs['speed'], tension_n=60.0,
                       motor_speed_radps=163.3 * inputs['speed'], battery_voltage_v=24.0, valid=True)
        state_pub.publish(s)
        glider_pub.publish(GliderState(link_ok=True, relative_altitude_m=inputs['alt'], airspeed_mps=24.0))
    w.inputs, w.feed = inputs, feed
    try:
        assert w.wait_for_node('controller', 30.0), proc.output()
        yield w, proc
    finally:
        w.close()
        proc.stop()


def call_mode(w, mode):
    from kite_interfaces.srv import SetMode
    return w.call(SetMode, '/controller/set_mode', SetMode.Request(mode=mode, origin='test'), 10.0)


def test_set_mode_refused_then_accepted_and_status_published(graph):
    from kite_interfaces.msg import ControllerStatus as CS
    w, proc = graph
    r = call_mode(w, CS.MODE_AUTO)
    assert not r.accepted and 'no winch state' in r.reason and r.mode == CS.MODE_STOP
    timer = w.node.create_timer(0.02, w.feed)
    try:
        assert w.wait_for_message('/controller/status', 20.0), proc.output()
        w.inputs['alt'] = 0.5
        assert w.wait_for(lambda: (r := call_mode(w, CS.MODE_DEPLOY)) and not r.accepted
                          and 'on the ground' in r.reason, 15.0), proc.output()
        w.inputs['alt'] = 80.0
        r = call_mode(w, CS.MODE_DEPLOY)
        while not r.accepted and 'on the ground' in r.reason:     # a stale on-ground sample in flight
            r = call_mode(w, CS.MODE_DEPLOY)
        assert r.accepted and r.mode == CS.MODE_DEPLOY, r.reason
        st = w.wait_for_message('/controller/status', 10.0, where=lambda m: m.mode == CS.MODE_DEPLOY)
        assert st is not None and st.mode_name == 'DEPLOY' and st.deploy_current_a == 20.0
        cmd = w.wait_for_message('/winch/command', 10.0, where=lambda m: m.arm)
        assert cmd is not None
        # Figure 10.8 at omega = 326.6 rad/s, I_set = -20 A: 0.0491*326.6 - 20*0.177
        cmd = w.wait_for_message('/winch/command', 10.0, where=lambda m: abs(m.main_voltage_v - 12.496) < 0.05)
        assert cmd is not None, w.last('/winch/command')
        r = call_mode(w, CS.MODE_LAUNCH)
        assert not r.accepted and 'only from STOP' in r.reason
        # strictly increasing (a loaded test subscriber may drop some from its queue; the driver counts gaps)
        seqs = [m.sequence for m in list(w.messages['/winch/command'])[-20:]]
        assert all(b > a for a, b in zip(seqs, seqs[1:], strict=False)) and len(seqs) >= 5
        # the estimator goes quiet: FAULT with the reason, then STOP clears it
        w.node.destroy_timer(timer)
        timer = None
        st = w.wait_for_message('/controller/status', 10.0, where=lambda m: m.mode == CS.MODE_FAULT)
        assert st is not None and 'old' in st.last_transition_reason and st.limit_flags & CS.LIMIT_STALE_ESTIMATE
        r = call_mode(w, CS.MODE_AUTO)
        assert not r.accepted and 'request STOP first' in r.reason
        assert call_mode(w, CS.MODE_STOP).accepted
    finally:
        if timer is not None:
            w.node.destroy_timer(timer)


def test_parameters_refused_with_reason_and_changed_at_run_time(graph):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    w, proc = graph

    def set_param(name, value):
        p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        return w.call(SetParameters, '/controller/set_parameters', SetParameters.Request(parameters=[p]),
                      10.0).results[0]
    r = set_param('deploy_current_a', 99.0)
    assert not r.successful and 'deploy_current_a' in r.reason and '99' in r.reason
    r = set_param('cable_min_m', 350.0)
    assert not r.successful and 'cable_max_m' in r.reason
    assert set_param('deploy_current_a', 15.0).successful
    st = w.wait_for_message('/controller/status', 15.0, where=lambda m: m.deploy_current_a == 15.0)
    assert st is not None, proc.output()


def test_rearms_a_watchdog_latched_driver_but_not_after_estop(graph):
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import WinchSensors
    w, proc = graph
    sensors_pub = w.node.create_publisher(WinchSensors, '/winch/sensors', 10)
    flags = {'value': 0}

    def feed():
        w.feed()
        sensors_pub.publish(WinchSensors(fault_flags=flags['value']))
    timer = w.node.create_timer(0.02, feed)
    try:
        assert w.wait_for_message('/controller/status', 20.0), proc.output()
        r = call_mode(w, CS.MODE_DEPLOY)
        deadline = time.monotonic() + 15.0
        while not r.accepted and 'no winch state' in r.reason and time.monotonic() < deadline:
            r = call_mode(w, CS.MODE_DEPLOY)   # the fed state has not reached the controller yet
        assert r.accepted, r.reason
        n = w.count('/winch/command')
        # well after the arm window, the driver reports its watchdog latch: the controller re-arms
        assert w.wait_for(lambda: w.count('/winch/command') > n + 50, 20.0)
        flags['value'] = 1 | 256
        n = w.count('/winch/command')
        assert w.wait_for(lambda: any(m.arm for m in list(w.messages['/winch/command'])[n:]), 10.0)
        # an e-stop: FAULT, and no more arming
        flags['value'] = 2
        st = w.wait_for_message('/controller/status', 10.0, where=lambda m: m.mode == CS.MODE_FAULT)
        assert st is not None and '0x2' in st.last_transition_reason
        n = w.count('/winch/command')
        assert w.wait_for(lambda: w.count('/winch/command') > n + 25, 10.0)
        assert not any(m.arm for m in list(w.messages['/winch/command'])[n + 5:])
    finally:
        w.node.destroy_timer(timer)
