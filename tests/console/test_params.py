"""Set-point parameters as the console reads them from descriptors and checks them (no rclpy)."""
import math

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, ParameterValue

from kite_control.console.params import (
    check_value,
    info_from_descriptor,
    parameter_msg,
    select_setpoints,
    value_from_msg,
)
from kite_control.console.units import split_unit

DBL, INT = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER


def _info(name='deploy_current_a', lo=0.0, hi=29.0, step=0.0, t=DBL, value=20.0, read_only=False):
    d = ParameterDescriptor(name=name, type=t, description='reel-out current', read_only=read_only)
    if t == DBL:
        d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=step)]
    else:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=int(step))]
    return info_from_descriptor(d, value)


def test_units_from_name_suffix():
    assert split_unit('deploy_current_a') == ('deploy current', 'A')
    assert split_unit('cable_max_m') == ('cable max', 'm')
    assert split_unit('pitch_deploy_rad') == ('pitch deploy', 'rad')
    assert split_unit('max_speed_mps') == ('max speed', 'm/s')
    assert split_unit('launch_time_s') == ('launch time', 's')
    assert split_unit('gain') == ('gain', '')


def test_descriptor_range_and_unit():
    info = _info()
    assert (info.min, info.max, info.unit, info.label) == (0.0, 29.0, 'A', 'deploy current')
    assert info.allowed() == '[0, 29] A'
    j = info.to_json()
    assert j['min'] == 0.0 and j['max'] == 29.0 and j['type'] == 'float' and j['value'] == 20.0


def test_check_accepts_in_range_and_strings():
    assert check_value(_info(), 12.5) == (12.5, None)
    assert check_value(_info(), ' 7 ') == (7.0, None)
    assert check_value(_info(), 0) == (0.0, None)


def test_check_refuses_with_reason_naming_parameter_value_and_range():
    v, reason = check_value(_info(), 99)
    assert v is None and "'deploy_current_a'" in reason and '99' in reason and '[0, 29] A' in reason
    assert 'out of range' in reason
    for bad in ('abc', '', float('nan'), float('inf'), True, None, [1]):
        v, reason = check_value(_info(), bad)
        assert v is None and 'deploy_current_a' in reason, bad


def test_check_integer_and_step_and_read_only():
    info = _info('cycles_max', 0, 10, 2, t=INT, value=4)
    assert check_value(info, 4) == (4, None)
    assert check_value(info, '6') == (6, None)
    assert 'whole number' in check_value(info, 4.5)[1] or 'not a number' in check_value(info, 4.5)[1]
    assert 'step' in check_value(info, 5)[1]
    assert 'read-only' in check_value(_info(read_only=True), 1.0)[1]


def test_select_setpoints_filters_by_pattern_type_and_read_only():
    infos = [_info('deploy_current_a'), _info('pitch_deploy_rad', -0.5, 0.6, value=0.35),
             _info('control_rate_hz', 1, 100, value=50.0), _info('cable_max_m', read_only=True),
             info_from_descriptor(ParameterDescriptor(name='use_sim_time', type=ParameterType.PARAMETER_BOOL), False)]
    names = [i.name for i in select_setpoints(infos, 'current|pitch|cable')]
    assert names == ['deploy_current_a', 'pitch_deploy_rad']
    everything = ['deploy_current_a', 'pitch_deploy_rad', 'control_rate_hz']   # the node's order
    assert [i.name for i in select_setpoints(infos, '')] == everything
    assert [i.name for i in select_setpoints(infos, '^nothing_matches$')] == everything


def test_value_messages_round_trip():
    info = _info()
    msg = parameter_msg(info, 12.0)
    assert msg.name == 'deploy_current_a' and msg.value.type == DBL and msg.value.double_value == 12.0
    assert value_from_msg(ParameterValue(type=INT, integer_value=3)) == 3
    assert value_from_msg(ParameterValue(type=DBL, double_value=math.pi)) == math.pi
    assert _info(value=float('nan')).to_json()['value'] is None


def test_a_grouped_parameter_is_labelled_with_its_group():
    assert split_unit('cycle.deploy_current_a') == ('deploy current (cycle)', 'A')
    assert split_unit('launch.time_s') == ('time (launch)', 's')
