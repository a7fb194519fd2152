"""The driver (sim backend) with the real kite_sim `sim` node: watchdog, e-stop and trips via fault injection.

Skipped if the sim node does not come up. The sim's MAVLink goes to a port nobody listens on.
"""
import os
import re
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
# acceptance: neutral at the sim within the 100 ms watchdog + one 20 ms frame; JITTER_S is the load allowance
# (DDS delivery and scheduling on this shared 2-core machine; docs/perf/driver.md has the figures under lock)
FRAME_S, WATCHDOG_S, JITTER_S = 0.02, 0.1, 0.08
SERVICE_ALLOWANCE_S = 0.5   # e-stop at the sim: one frame + the DDS service delivery (13-151 ms per call at load 11)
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
        truth = truth_pulse(w, 1500.0, 5.0, after=t_kill)                  # the sim got neutral
        assert truth is not None
        servo = list(w.messages['/hw/servo'])
        last_active = max(i for i, m in enumerate(servo) if m.main_pulse_us > 1600.0)
        first = next(m for m in servo[last_active:] if m.main_pulse_us == 1500.0)
        t_first = stamp_to_s(first.header.stamp)
        stamps = [stamp_to_s(c.header.stamp) for c in w.messages['/winch/command']]
        assert stamps and min(stamps) <= t_first, (len(stamps), t_first, stamps[-3:], t_kill)
        last_cmd = max(t for t in stamps if t <= t_first)
        reaction = t_first - last_cmd
        # when the sim received it: no later than the newest pulse message of the first neutral truth
        received = stamp_to_s(truth.header.stamp) - truth.pulse_age_s - last_cmd
        print(f'watchdog: last command -> neutral frame {reaction * 1000:.1f} ms, -> received by the sim '
              f'<= {received * 1000:.1f} ms (bound {(WATCHDOG_S + FRAME_S) * 1000:.0f} ms + {JITTER_S * 1000:.0f} ms '
              'load allowance)')
        assert WATCHDOG_S <= reaction <= WATCHDOG_S + FRAME_S + JITTER_S
        assert received <= WATCHDOG_S + FRAME_S + JITTER_S
    finally:
        publisher.stop()


def test_estop_sim_receives_neutral(rig):
    w, start = rig
    procs, cmd = start()
    assert w.wait_for_message('/sim/truth', 30.0, lambda m: m.main_pulse_us > 1600.0), procs[1].output()
    client = w.node.create_client(EStop, '/winch_driver/estop')     # discovered before the clock starts
    assert client.wait_for_service(timeout_sec=10.0)
    t_call = time.time()
    future = client.call_async(EStop.Request(rearm=False, origin='test'))
    assert w.wait_for(future.done, 10.0)
    resp = future.result()
    assert resp.success
    truth = truth_pulse(w, 1500.0, 5.0, after=t_call)
    assert truth is not None
    assert w.wait_for_message('/winch/sensors', 5.0, lambda m: m.fault_flags & WinchSensors.FAULT_ESTOP)
    # the driver's side: request in -> neutral frame published (said in the answer), within one frame
    driver_ms = float(re.search(r'\(([0-9.]+) ms after the request', resp.message).group(1))
    received = stamp_to_s(truth.header.stamp) - truth.pulse_age_s - t_call
    print(f'e-stop: driver {driver_ms:.2f} ms (request -> neutral published); call -> received by the sim '
          f'<= {received * 1000:.1f} ms (includes the service delivery)')
    assert driver_ms <= FRAME_S * 1000
    assert received <= FRAME_S + SERVICE_ALLOWANCE_S


INJECTED = [
    # (sim fault, value, commanded (main V, storage V), then commanded, driver fault bit, words in the cause)
    ('encoder_dropout', SimFault.Request.FAULT_ENCODER_DROPOUT, 0.0, (6.0, 0.0), None,
     WinchSensors.FAULT_ENCODER_STALE, 'no encoder event'),
    ('battery_sag', SimFault.Request.FAULT_BATTERY_SAG, 9.0, (6.0, 0.0), None, WinchSensors.FAULT_UNDERVOLTAGE,
     'battery'),
    ('storage_overspeed', SimFault.Request.FAULT_STORAGE_OVERSPEED, 0.0, (0.0, 6.0), None,
     WinchSensors.FAULT_STORAGE_OVERSPEED, 'storage'),
    # a frozen 1122 is only evidence once the drive changes: 6 V -> 2 V must move a working reading by ~20 A
    ('stuck_main_current', SimFault.Request.FAULT_STUCK_MAIN_CURRENT, 0.0, (6.0, 0.0), (2.0, 0.0),
     WinchSensors.FAULT_SENSOR_RANGE, 'main current sensor stuck at'),
]


def test_sim_fault_injection_trips_the_driver(rig):
    """Each sim fault in turn on one sim + driver: trip, neutral at the sim, clear, re-arm."""
    w, start = rig
    procs, cmd = start('encoder_stale_current_a:=1.0', 'battery_hold_s:=0.3')
    # both seam streams matched (DDS discovers /hw/analog and /hw/encoder separately): the driver has counted
    # encoder events, or a stale encoder would be the discovery race, not the fault under test
    assert w.wait_for_message('/winch/sensors', 30.0, lambda m: m.encoder_events > 5), procs[1].output()[-2000:]
    for name, fault, value, command, then, bit, words in INJECTED:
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
        if then is not None:
            cmd.main_v, cmd.storage_v = then
        sensors = w.wait_for_message('/winch/sensors', 10.0, lambda m, b=bit, t1=t0: m.fault_flags & b
                                     and stamp_to_s(m.header.stamp) >= t1)
        assert sensors is not None, f'{name}: no trip\n' + procs[1].output()[-2000:]
        assert truth_pulse(w, 1500.0, 5.0, after=t0) is not None
        assert words in procs[1].output(), procs[1].output()[-2000:]
        print(f'{name}: driver fault after {stamp_to_s(sensors.header.stamp) - t0:.2f} s')
        resp = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=fault, active=False), 10.0)
        assert resp.success, resp.message
