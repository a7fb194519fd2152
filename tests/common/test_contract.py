"""kite_model.contract holds the message contract's constants for the plain-Python cores: every value is the
built kite_interfaces constant of the same name, and every constant of those messages is there."""
from kite_interfaces.msg import ControllerStatus, SimTruth, WinchSensors
from kite_interfaces.srv import SimFault
from kite_model import contract as C


def _msg_constants(cls, prefix):
    return {k: v for k, v in vars(cls).items() if k.startswith(prefix) and isinstance(v, int)
            and not k.startswith('_')}


def _ours(prefix):
    return {k: v for k, v in vars(C).items() if k.startswith(prefix) and isinstance(v, int)}


def test_modes_phases_and_limits_are_controller_status_constants():
    for prefix in ('MODE_', 'PHASE_', 'LIMIT_'):
        assert _ours(prefix) == _msg_constants(ControllerStatus, prefix), prefix
    assert C.MODE_NAMES == {v: k[len('MODE_'):] for k, v in _msg_constants(ControllerStatus, 'MODE_').items()}


def test_driver_faults_are_winch_sensors_constants():
    assert _ours('FAULT_') == _msg_constants(WinchSensors, 'FAULT_')
    assert set(C.FAULT_NAMES.values()) == {k[len('FAULT_'):] for k in _ours('FAULT_')} - {'NONE'}


def test_events_are_sim_truth_constants():
    assert _ours('EVENT_') == _msg_constants(SimTruth, 'EVENT_')


def test_sim_faults_are_sim_fault_constants_by_name():
    srv = _msg_constants(SimFault.Request, 'FAULT_')
    assert {f'FAULT_{name.upper()}': bit for name, bit in C.SIM_FAULTS.items()} == srv
    assert C.SIM_FAULT_LINK_LOSS == SimFault.Request.FAULT_LINK_LOSS


def test_flag_names_lists_the_set_bits():
    assert C.flag_names(C.FAULT_ESTOP | C.FAULT_UNDERVOLTAGE, C.FAULT_NAMES) == ['ESTOP', 'UNDERVOLTAGE']
    assert C.flag_names(0, C.LIMIT_NAMES) == []
