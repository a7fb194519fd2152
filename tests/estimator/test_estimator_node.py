"""The real estimator node over DDS: WinchSensors in, WinchState out one-to-one with the stamp copied."""
import math

import pytest
from synth import simulate

pytestmark = pytest.mark.integration


@pytest.fixture
def graph():
    from kite_common.qos import STREAM
    from kite_interfaces.msg import WinchSensors, WinchState

    from helpers.procs import start_node
    from helpers.ros import Watcher
    proc = start_node('kite_control', 'estimator')
    w = Watcher('estimator_test')
    from diagnostic_msgs.msg import DiagnosticArray
    w.subscribe(WinchState, '/winch/state', STREAM)
    w.subscribe(DiagnosticArray, '/diagnostics')
    pub = w.node.create_publisher(WinchSensors, '/winch/sensors', STREAM)
    try:
        assert w.wait_for_node('estimator', 30.0), proc.output()
        assert w.wait_for(lambda: pub.get_subscription_count() > 0
                          and w.node.count_publishers('/winch/state') > 0, 30.0), proc.output()
        yield proc, w, pub
    finally:
        w.close()
        proc.stop()


def _msg(s):
    from kite_common.timeutil import s_to_stamp
    from kite_interfaces.msg import WinchSensors
    m = WinchSensors()
    m.header.stamp = s_to_stamp(1000.0 + s.t_s)
    m.encoder_count = s.encoder_count
    m.encoder_event_time_s = s.encoder_event_time_s
    m.main_current_a = s.main_current_a
    m.storage_current_a = s.storage_current_a
    m.battery_voltage_v = s.battery_voltage_v
    m.main_applied_voltage_v = s.main_applied_voltage_v
    m.storage_applied_voltage_v = s.storage_applied_voltage_v
    return m


def _send(w, pub, msg, n_expected):
    pub.publish(msg)
    assert w.wait_for(lambda: w.count('/winch/state') >= n_expected, 10.0), f'no state for message {n_expected}'


def test_one_state_per_sensor_message_with_stamp_copied(graph):
    proc, w, pub = graph
    run = simulate(2.0, lambda t: 12.0, lambda t: 80.0, omega0=400.0)
    samples = run.samples[:200]
    for j, s in enumerate(samples):
        _send(w, pub, _msg(s), j + 1)
    states = list(w.messages['/winch/state'])
    assert len(states) == len(samples)
    for s, st in zip(samples, states, strict=True):
        assert abs(st.header.stamp.sec + st.header.stamp.nanosec * 1e-9 - (1000.0 + s.t_s)) < 1e-6
        assert st.estimator == 'kalman'
    last = states[-1]
    assert last.valid
    assert last.cable_speed_mps == pytest.approx(run.speed_mps[199], abs=0.02)
    assert last.tension_n == pytest.approx(80.0, abs=10.0)
    assert last.mech_energy_j > 0.0

    # a broken message: answered (one-to-one), marked invalid, the node keeps going
    bad = _msg(samples[-1])
    bad.header.stamp.sec += 1
    bad.main_current_a = math.nan
    _send(w, pub, bad, len(samples) + 1)
    assert not w.last('/winch/state').valid
    nxt = run.samples[200]
    _send(w, pub, _msg(nxt), len(samples) + 2)
    assert w.last('/winch/state').valid and proc.alive()
    assert 'main_current_a' in proc.output()
    # /diagnostics names the estimator, its rate and the bad sample
    diag = w.wait_for_message('/diagnostics', 10.0, where=lambda m: any(
        st.name.endswith('estimator') and any(kv.key == 'bad_samples' and kv.value == '1' for kv in st.values)
        for st in m.status))
    assert diag is not None
    values = {kv.key: kv.value for kv in diag.status[0].values}
    assert values['estimator'] == 'kalman' and 'rate_hz' in values and int(values['samples']) >= 201


def test_estimator_chosen_by_parameter_at_run_time(graph):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    proc, w, pub = graph
    req = SetParameters.Request(parameters=[Parameter(
        name='estimator', value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value='lag'))])
    assert w.call(SetParameters, '/estimator/set_parameters', req, 10.0).results[0].successful
    bad = SetParameters.Request(parameters=[Parameter(
        name='lag.speed_tau_s', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=-1.0))])
    result = w.call(SetParameters, '/estimator/set_parameters', bad, 10.0).results[0]
    assert not result.successful and 'lag.speed_tau_s' in result.reason
    run = simulate(0.5, lambda t: 12.0, lambda t: 80.0, omega0=400.0)
    for j, s in enumerate(run.samples[:20]):
        _send(w, pub, _msg(s), j + 1)
    assert w.last('/winch/state').estimator == 'lag'


def test_a_burst_is_answered_one_to_one_in_order(graph):
    """Messages published back to back (faster than one executor wake-up each, as a replay at R = 10 or
    a busy machine delivers them): every one answered, in order, none dropped."""
    proc, w, pub = graph
    run = simulate(4.0, lambda t: 12.0, lambda t: 80.0, omega0=400.0)
    msgs = [_msg(s) for s in run.samples[:480]]
    for m in msgs:  # no waiting in between
        pub.publish(m)
    assert w.wait_for(lambda: w.count('/winch/state') >= len(msgs), 30.0), w.count('/winch/state')
    got = [(st.header.stamp.sec, st.header.stamp.nanosec) for st in w.messages['/winch/state']]
    assert got == [(m.header.stamp.sec, m.header.stamp.nanosec) for m in msgs]
