"""The driver (sim backend) with the real kite_sim `sim` node: watchdog, e-stop and trips via fault injection.

Skipped if the sim node does not come up. The sim's MAVLink goes to a port nobody listens on.
"""
import os
import signal
import sys
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from seam import InProcessCommander, command_publisher_cmd  # noqa: E402

from kite_common.timeutil import stamp_to_s  # noqa: E402
from kite_interfaces.msg import HwServo, SimTruth, WinchCommand, WinchSensors  # noqa: E402
from kite_interfaces.srv import EStop, SimFault  # noqa: E402

from helpers.procs import Proc, start_node  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

pytestmark = pytest.mark.integration
FRAME_S, WATCHDOG_S, JITTER_S = 0.02, 0.1, 0.08  # allowance: scheduling on a loaded 2-core machine
SIM_PARAMS = ('-p', f'mavlink_url:=udpout:127.0.0.1:{15000 + os.getpid() % 1000}')


@pytest.fixture
def rig():
    w = Watcher('driver_sim_watcher')
    w.subscribe(HwServo, '/hw/servo')
    w.subscribe(SimTruth, '/sim/truth', keep=5000)
    w.subscribe(WinchSensors, '/winch/sensors', keep=5000)
    w.subscribe(WinchCommand, '/winch/command', keep=500)
    procs = []

    def start(*driver_params, commander=True):
        procs.append(start_node('kite_sim', 'sim', *SIM_PARAMS))
        args = []
        for p in driver_params:
            args += ['-p', p]
        procs.append(start_node('kite_winch_driver', 'winch_driver', *args))
        if not w.wait_for_message('/sim/truth', 30.0):
            pytest.skip('the kite_sim sim node did not publish /sim/truth: ' + procs[0].output()[-500:])
        cmd = InProcessCommander(w, main_v=6.0) if commander else None
        return procs, cmd
    yield w, start
    w.close()
    for p in reversed(procs):
        p.stop()


def truth_pulse(w, pulse, timeout=20.0, after=0.0):
    return w.wait_for_message('/sim/truth', timeout, lambda m: abs(m.main_pulse_us - pulse) < 1.0
                              and stamp_to_s(m.header.stamp) >= after)


def test_killed_controller_sim_receives_neutral(rig):
    w, start = rig
    procs, _ = start(commander=False)
    publisher = Proc(command_publisher_cmd(6.0, 0.0), name='cmd_publisher')
    try:
        assert w.wait_for_message('/hw/servo', 30.0, lambda m: m.main_pulse_us > 1600.0), procs[1].output()
        assert w.wait_for_message('/sim/truth', 10.0, lambda m: m.main_pulse_us > 1600.0)  # the sim follows
        assert w.wait_for(lambda: w.count('/winch/command') > 10, 20.0), 'the watcher never saw the commands'
        publisher.signal(signal.SIGKILL)
        publisher.wait(5.0)
        t_kill = time.time()
        assert truth_pulse(w, 1500.0, 5.0, after=t_kill) is not None      # the sim got neutral
        servo = list(w.messages['/hw/servo'])
        last_active = max(i for i, m in enumerate(servo) if m.main_pulse_us > 1600.0)
        first = next(m for m in servo[last_active:] if m.main_pulse_us == 1500.0)
        t_first = stamp_to_s(first.header.stamp)
        stamps = [stamp_to_s(c.header.stamp) for c in w.messages['/winch/command']]
        assert stamps and min(stamps) <= t_first, (len(stamps), t_first, stamps[-3:], t_kill)
        last_cmd = max(t for t in stamps if t <= t_first)
        reaction = t_first - last_cmd
        print(f'watchdog reaction with the sim: {reaction * 1000:.1f} ms')
        assert WATCHDOG_S <= reaction <= WATCHDOG_S + FRAME_S + JITTER_S
    finally:
        publisher.stop()


def test_estop_sim_receives_neutral(rig):
    w, start = rig
    procs, cmd = start()
    assert w.wait_for_message('/sim/truth', 30.0, lambda m: m.main_pulse_us > 1600.0), procs[1].output()
    t_call = time.time()
    resp = w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=False, origin='test'), 10.0)
    assert resp.success
    assert truth_pulse(w, 1500.0, 5.0, after=t_call) is not None
    assert w.wait_for_message('/winch/sensors', 5.0, lambda m: m.fault_flags & WinchSensors.FAULT_ESTOP)


INJECTED = [
    # (sim fault, value, commanded (main V, storage V), driver fault bit)
    ('encoder_dropout', SimFault.Request.FAULT_ENCODER_DROPOUT, 0.0, (6.0, 0.0), WinchSensors.FAULT_ENCODER_STALE),
    ('battery_sag', SimFault.Request.FAULT_BATTERY_SAG, 9.0, (6.0, 0.0), WinchSensors.FAULT_UNDERVOLTAGE),
    ('storage_overspeed', SimFault.Request.FAULT_STORAGE_OVERSPEED, 0.0, (0.0, 6.0),
     WinchSensors.FAULT_STORAGE_OVERSPEED),
]


def test_sim_fault_injection_trips_the_driver(rig):
    """Each sim fault in turn on one sim + driver: trip, neutral at the sim, clear, re-arm."""
    w, start = rig
    procs, cmd = start('encoder_stale_current_a:=1.0', 'battery_hold_s:=0.3')
    for name, fault, value, command, bit in INJECTED:
        cmd.main_v, cmd.storage_v = command
        t_rearm = time.time()
        assert w.wait_for(lambda: w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=True, origin='test'),
                                         10.0).success, 15.0), name
        assert w.wait_for_message('/winch/sensors', 30.0, lambda m, c=command, t1=t_rearm: m.fault_flags == 0
                                  and stamp_to_s(m.header.stamp) >= t1
                                  and abs(m.main_applied_voltage_v - c[0]) < 0.5
                                  and abs(m.storage_applied_voltage_v - c[1]) < 0.5), \
            f'{name}: driver not following\n' + procs[1].output()[-2000:]
        t0 = time.time()
        resp = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=fault, active=True, value=value), 10.0)
        assert resp.success, resp.message
        sensors = w.wait_for_message('/winch/sensors', 10.0, lambda m, b=bit, t1=t0: m.fault_flags & b
                                     and stamp_to_s(m.header.stamp) >= t1)
        assert sensors is not None, f'{name}: no trip\n' + procs[1].output()[-2000:]
        assert truth_pulse(w, 1500.0, 5.0, after=t0) is not None
        print(f'{name}: driver fault after {stamp_to_s(sensors.header.stamp) - t0:.2f} s')
        resp = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=fault, active=False), 10.0)
        assert resp.success, resp.message
