"""ROS messages -> JSON frames for the page (message classes only, no rclpy)."""
import json

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from kite_control.console import frames
from kite_interfaces.msg import ControllerStatus, CycleStats, GliderState, LinkStatus, WinchState


def test_winch_frame_is_si_and_json_safe():
    m = WinchState(estimator='lag', cable_length_m=123.4, cable_speed_mps=2.5, tension_n=float('nan'),
                   main_current_a=-12.0, battery_voltage_v=24.1, main_applied_voltage_v=13.0,
                   mech_power_w=float('inf'), elec_power_generated_w=150.0, valid=True)
    m.header.stamp.sec, m.header.stamp.nanosec = 10, 500_000_000
    f = frames.winch_frame(m)
    assert f['cable_length_m'] == 123.4 and f['main_current_a'] == -12.0 and f['main_voltage_v'] == 13.0
    assert f['elec_power_w'] == 150.0 and f['stamp'] == 10.5 and f['valid'] is True
    assert f['tension_n'] is None and f['mech_power_w'] is None
    json.dumps(f, allow_nan=False)


def test_glider_frame_uses_altitude_above_winch():
    m = GliderState(pitch_rad=0.35, pitch_setpoint_rad=0.349, airspeed_mps=22.0, altitude_m=310.0,
                    relative_altitude_m=110.0, link_ok=True)
    f = frames.glider_frame(m)
    assert f['altitude_m'] == 110.0 and f['altitude_msl_m'] == 310.0 and f['pitch_rad'] == 0.35


def test_controller_frame_cycles_limits_and_mode_name():
    c1 = CycleStats(index=1, duration_s=30.0, mech_energy_j=3000.0, elec_energy_generated_j=2000.0,
                    mean_mech_power_w=100.0, mean_elec_power_w=66.7, efficiency=0.667)
    m = ControllerStatus(mode=ControllerStatus.MODE_AUTO, phase=ControllerStatus.PHASE_REEL_OUT,
                         cycle_count=1, cycles=[c1], last_cycle=c1,
                         limit_flags=ControllerStatus.LIMIT_CABLE_MAX | ControllerStatus.LIMIT_LINK_LOST,
                         last_transition_reason='relay at 150 m')
    f = frames.controller_frame(m)
    assert f['mode'] == 4 and f['mode_name'] == 'AUTO' and f['phase'] == 'REEL-OUT'
    assert f['limits'] == ['cable at maximum length', 'autopilot link lost']
    assert len(f['cycles']) == 1 and f['cycles'][0]['efficiency'] == 0.667 and f['cycles'][0]['elec_energy_j'] == 2000.0
    assert f['reason'] == 'relay at 150 m'
    only_last = frames.controller_frame(ControllerStatus(last_cycle=c1))
    assert [c['index'] for c in only_last['cycles']] == [1]
    assert frames.controller_frame(ControllerStatus())['cycles'] == []


def test_link_and_diagnostics():
    f = frames.link_frame(LinkStatus(connected=False, last_heartbeat_age_s=float('inf'), bad_crc=3))
    assert f['connected'] is False and f['heartbeat_age_s'] is None and f['bad_crc'] == 3
    arr = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.ERROR, name='/winch_driver',
                                                   message='e-stop latched',
                                                   values=[KeyValue(key='faults', value='0x2')])])
    [e] = frames.diagnostic_entries(arr)
    assert e == {'name': 'winch_driver', 'level': 'error', 'message': 'e-stop latched', 'values': {'faults': '0x2'}}
