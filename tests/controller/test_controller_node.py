"""The real controller process over DDS: set_mode accepted/refused with reasons, status, commands, params."""
import time

import pytest

from kite_control.control.settings import ControllerSettings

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

    fed = set()

    def feed():
        s = WinchState(cable_length_m=inputs['length'], cable_speed_mps=inputs['speed'], tension_n=60.0,
                       motor_speed_radps=163.3 * inputs['speed'], battery_voltage_v=24.0, valid=True)
        s.header.stamp = w.node.get_clock().now().to_msg()     # the sensor stamp the estimator copies
        fed.add((s.header.stamp.sec, s.header.stamp.nanosec))
        state_pub.publish(s)
        glider_pub.publish(GliderState(link_ok=True, relative_altitude_m=inputs['alt'], airspeed_mps=24.0))
    w.inputs, w.feed, w.fed = inputs, feed, fed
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
        assert st is not None and st.mode_name == 'DEPLOY'
        i_set = ControllerSettings().cycle.deploy_current_a
        assert st.deploy_current_a == i_set
        cmd = w.wait_for_message('/winch/command', 10.0, where=lambda m: m.arm)
        assert cmd is not None
        # Figure 10.8 at omega = 326.6 rad/s, I_set = -i_set: 0.0491*326.6 - i_set*0.177
        v_law = 0.0491 * 326.6 - i_set * 0.177
        cmd = w.wait_for_message('/winch/command', 10.0, where=lambda m: abs(m.main_voltage_v - v_law) < 0.05)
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


def test_each_command_carries_the_sensor_stamp_of_the_state_it_was_computed_from(graph):
    w, proc = graph
    timer = w.node.create_timer(0.008, w.feed)        # the driver's 125 Hz readings
    try:
        def stamped():
            return [m for m in list(w.messages['/winch/command'])
                    if m.source_stamp.sec or m.source_stamp.nanosec]
        assert w.wait_for(lambda: len(stamped()) >= 50, 20.0), proc.output()
        for m in stamped():
            src = (m.source_stamp.sec, m.source_stamp.nanosec)
            assert src in w.fed
            assert (m.header.stamp.sec, m.header.stamp.nanosec) >= src      # computed after its reading
    finally:
        w.node.destroy_timer(timer)


def test_parameters_refused_with_reason_and_changed_at_run_time(graph):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    w, proc = graph

    def set_param(name, value):
        p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        return w.call(SetParameters, '/controller/set_parameters', SetParameters.Request(parameters=[p]),
                      10.0).results[0]
    r = set_param('cycle.deploy_current_a', 99.0)
    assert not r.successful and 'cycle.deploy_current_a' in r.reason and '99' in r.reason
    r = set_param('cycle.cable_min_m', 350.0)
    assert not r.successful and 'cycle.cable_max_m' in r.reason
    assert set_param('cycle.deploy_current_a', 12.0).successful
    st = w.wait_for_message('/controller/status', 15.0, where=lambda m: m.deploy_current_a == 12.0)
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


def test_cable_break_in_the_full_graph_faults_and_drives_neutral():
    """Sim (baseline, airborne: a calm start on the held winch), driver (sim backend), estimator and
    controller as processes; AUTO; the sim's cable_break fault -> the controller's FAULT naming the cable
    (cable_break_time_s shortened to 3 s to keep the test short), drives to neutral, retrieve pitch."""
    from kite_interfaces.msg import ControllerStatus as CS
    from kite_interfaces.msg import SimTruth, WinchSensors
    from kite_interfaces.srv import SimFault
    procs = [start_node('kite_sim', 'sim', '-p', 'scenario:=baseline', '-p', 'start_airborne:=true',
                        '-p', 'mavlink_url:=udpout:127.0.0.1:9'),          # no bridge: MAVLink to the discard port
             start_node('kite_winch_driver', 'winch_driver', '-p', 'backend:=sim'),
             start_node('kite_control', 'estimator'),
             start_node('kite_control', 'controller', '-p', 'start_mode:=auto', '-p',
                        'reactions.require_autopilot:=false',
                        '-p', 'reactions.cable_break_time_s:=3.0', '-p', 'reactions.estimate_timeout_s:=1.5')]
    w = Watcher('cable_break_test')
    logs = lambda: '\n'.join(f'--- {p.name}:\n' + p.output()[-2500:] for p in procs)   # noqa: E731
    try:
        w.subscribe(CS, '/controller/status', keep=2000)
        w.subscribe(SimTruth, '/sim/truth', keep=5000)
        w.subscribe(WinchSensors, '/winch/sensors', keep=50)
        since = [None]

        def driving():   # AUTO, driver healthy, pulses engaged (the winch unlocked) for 1 s
            st, ws, tr = w.last('/controller/status'), w.last('/winch/sensors'), w.last('/sim/truth')
            ok = (st is not None and st.mode == CS.MODE_AUTO and ws is not None and ws.fault_flags == 0
                  and tr is not None and tr.pulses_engaged)
            since[0] = (since[0] or time.monotonic()) if ok else None
            return ok and time.monotonic() - since[0] >= 1.0
        assert w.wait_for(driving, 60.0), (w.last('/controller/status'), w.last('/winch/sensors'), logs())
        res = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_CABLE_BREAK,
                                                                     active=True), 10.0)
        assert res is not None and res.success, res
        t_inject = time.monotonic()
        st = w.wait_for_message('/controller/status', 20.0, where=lambda m: m.mode == CS.MODE_FAULT)
        assert st is not None, (w.last('/controller/status'), logs())
        t_fault = time.monotonic()
        assert 'cable' in st.last_transition_reason, st.last_transition_reason
        assert st.limit_flags & 512, st.limit_flags                     # LIMIT_CABLE_BREAK (limits.py)
        assert st.pitch_setpoint_rad == pytest.approx(st.pitch_retrieve_rad)
        # the ramp of Figure 10.12 (1.5 s) brings the command to zero and the Sabertooth to neutral
        st = w.wait_for_message('/controller/status', 15.0, where=lambda m: m.mode == CS.MODE_FAULT
                                and m.main_voltage_cmd_v == 0.0 and m.storage_voltage_cmd_v == 0.0)
        assert st is not None, (w.last('/controller/status'), logs())
        tr = w.wait_for_message('/sim/truth', 15.0, where=lambda m: not m.pulses_engaged or m.pulse_age_s > 0.06
                                or (abs(m.main_pulse_us - 1500.0) < 0.5 and abs(m.storage_pulse_us - 1500.0) < 0.5))
        assert tr is not None, (w.last('/sim/truth'), logs())
        print(f'cable break: inject -> FAULT {1000 * (t_fault - t_inject):.0f} ms, '
              f'-> neutral {1000 * (time.monotonic() - t_inject):.0f} ms')
    finally:
        w.close()
        for p in reversed(procs):
            p.stop()
