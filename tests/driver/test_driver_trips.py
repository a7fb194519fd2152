"""Each driver trip over DDS: one driver (sim backend) against the stand-in seam, re-armed between trips."""
import os
import sys
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from seam import FakeSeam, InProcessCommander  # noqa: E402

from kite_common.timeutil import stamp_to_s  # noqa: E402
from kite_interfaces.msg import HwServo, WinchSensors  # noqa: E402
from kite_interfaces.srv import EStop  # noqa: E402

from helpers.procs import start_node  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

pytestmark = pytest.mark.integration
ACTIVE_PULSE = 1625.0  # 6 V of 24 V


def driver_status(w, where=lambda s: True):
    for arr in reversed(w.messages['/diagnostics']):
        for s in arr.status:
            if s.name == '/winch_driver' and where(s):
                return s
    return None


TRIPS = [
    # (name, what the seam does, fault bit, words in the cause)
    ('main_overcurrent', dict(main_a=-33.0), WinchSensors.FAULT_MAIN_OVERCURRENT, 'peak'),
    ('main_at_sensor_rail', dict(main_ratio=0.0), WinchSensors.FAULT_MAIN_OVERCURRENT, 'peak for 4 readings'),
    ('undervoltage', dict(battery_v=15.0), WinchSensors.FAULT_UNDERVOLTAGE, 'battery'),
    ('storage_overspeed', dict(storage_a=-25.0), WinchSensors.FAULT_STORAGE_OVERSPEED, 'storage motor speed'),
    ('storage_unloaded', dict(storage_a=0.0), WinchSensors.FAULT_STORAGE_OVERSPEED, 'unloaded'),
    ('encoder_stale', dict(encoder_on=False, main_a=8.0), WinchSensors.FAULT_ENCODER_STALE, 'encoder'),
    ('sensor_range', dict(main_ratio=1.2), WinchSensors.FAULT_SENSOR_RANGE, 'outside its valid range'),
    ('device_detached', dict(analog_on=False), WinchSensors.FAULT_DEVICE_DETACHED, 'no analog sensor reading'),
]
HEALTHY = dict(main_a=0.0, storage_a=4.0, battery_v=24.0, main_ratio=None, encoder_on=True, analog_on=True)


@pytest.fixture(scope='module')
def tripping_rig():
    """One driver for all the trips (each test restores the seam and re-arms through the EStop service)."""
    w = Watcher('driver_trip_watcher')
    w.subscribe(HwServo, '/hw/servo')
    w.subscribe(WinchSensors, '/winch/sensors', keep=2000)
    w.subscribe(DiagnosticArray, '/diagnostics', keep=200)
    proc = start_node('kite_winch_driver', 'winch_driver', '-p', 'battery_hold_s:=0.2')
    seam = FakeSeam(w)
    seam.set(**HEALTHY)
    cmd = InProcessCommander(w, main_v=6.0, storage_v=12.0)
    try:
        assert w.wait_for_node('winch_driver', 20.0), proc.output()
        yield w, proc, seam, cmd
    finally:
        w.close()
        proc.stop()


@pytest.mark.parametrize('name,seam_values,bit,words', TRIPS, ids=[t[0] for t in TRIPS])
def test_trip_drives_neutral_and_reports_the_cause(tripping_rig, name, seam_values, bit, words):
    w, proc, seam, cmd = tripping_rig
    t_set = time.time()
    seam.set(**HEALTHY)
    # the driver has seen healthy readings (no queued old ones left) before the re-arm
    assert w.wait_for_message('/winch/sensors', 10.0, lambda m: stamp_to_s(m.header.stamp) >= t_set + 0.2
                              and abs(m.storage_current_a - 4.0) < 0.5 and abs(m.main_current_a) < 0.5
                              and abs(m.battery_voltage_v - 24.0) < 0.5), proc.output()[-2000:]
    t_rearm = time.time()
    assert w.wait_for(lambda: w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=True, origin='test'),
                                     10.0).success, 10.0)
    assert w.wait_for_message('/winch/sensors', 10.0, lambda m: m.fault_flags == 0 and m.main_pulse_us == ACTIVE_PULSE
                              and stamp_to_s(m.header.stamp) >= t_rearm), proc.output()[-2000:]
    t0 = time.time()
    seam.set(**seam_values)
    sensors = w.wait_for_message('/winch/sensors', 10.0, lambda m: m.fault_flags & bit
                                 and stamp_to_s(m.header.stamp) >= t0)
    assert sensors is not None, proc.output()[-2000:]
    print(f'{name}: fault {stamp_to_s(sensors.header.stamp) - t0:.3f} s after the seam changed')
    assert w.wait_for_message('/hw/servo', 5.0, lambda m: m.main_pulse_us == 1500.0 and m.storage_pulse_us == 1500.0
                              and stamp_to_s(m.header.stamp) >= t0) is not None
    assert w.wait_for(lambda: driver_status(w, lambda s: words in s.message) is not None, 5.0), \
        [s.message for a in w.messages['/diagnostics'][-5:] for s in a.status]
    # latched while the controller keeps sending armed commands
    n = w.count('/hw/servo')
    assert w.wait_for(lambda: w.count('/hw/servo') > n + 5, 5.0)
    assert all(m.main_pulse_us == 1500.0 for m in w.messages['/hw/servo'][n:])
    # a re-arm is refused while the cause is present (the storage causes exist only while it is driven,
    # a stale encoder is judged again over encoder_stale_s after the re-arm)
    if name in ('main_overcurrent', 'main_at_sensor_rail', 'undervoltage', 'sensor_range', 'device_detached'):
        assert not w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=True, origin='test'), 10.0).success
    assert proc.alive()
