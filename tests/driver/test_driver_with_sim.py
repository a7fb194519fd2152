"""The driver (sim backend) with the real kite_sim `sim` node: watchdog, e-stop and trips via fault injection.

Every trip of issue 4 goes through a sim fault here: encoder dropout, battery sag, storage overspeed and a stuck
main current sensor (test_sim_fault_injection_trips_the_driver); the main-current peak and I^2t trips (a jammed
drum), the out-of-range sensor (a broken or shorted 1122 signal wire) and the device detach (the InterfaceKit
off the USB) in test_winch_faults_trip_the_driver.

Skipped if the sim node does not come up. The sim's MAVLink goes to a port nobody listens on.
"""
import math
import os
import re
import signal
import sys
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray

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
    w.subscribe(DiagnosticArray, '/diagnostics', keep=2000)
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


WINCH_FAULTS = [
    # (case, sim fault, value, commanded main V, driver fault bit, words in the cause, main current band at the
    # trip: the largest |reading| from the injection to the trip, A)
    # a jammed drum has no back emf: 6 V / 0.177 ohm = 34 A, above the 29 A peak (4 readings)
    ('drum_jam_peak', SimFault.Request.FAULT_DRUM_JAM, 0.0, 6.0, WinchSensors.FAULT_MAIN_OVERCURRENT,
     'peak for', (29.0, 50.0)),
    # 3 V: 17 A, under the peak but over the 12.5 A continuous rating: the I^2t trip (1 s thermal time constant)
    ('drum_jam_i2t', SimFault.Request.FAULT_DRUM_JAM, 0.0, 3.0, WinchSensors.FAULT_MAIN_OVERCURRENT,
     'I^2t', (12.5, 29.0)),
    # a broken signal wire reads 0 (the sim's default), one shorted to the +5 V pin reads 1
    ('sensor_wire_broken', SimFault.Request.FAULT_SENSOR_WIRE, 0.0, 6.0, WinchSensors.FAULT_SENSOR_RANGE,
     'main current sensor (1122) voltage ratio = 0.0 outside', None),
    ('sensor_wire_shorted', SimFault.Request.FAULT_SENSOR_WIRE, 1.0, 6.0, WinchSensors.FAULT_SENSOR_RANGE,
     'main current sensor (1122) voltage ratio = 1.0 outside', None),
    ('analog_detach', SimFault.Request.FAULT_ANALOG_DETACH, 0.0, 6.0, WinchSensors.FAULT_DEVICE_DETACHED,
     'no analog sensor reading', None),
]
WINCH_FAULT_DRIVER_PARAMS = (
    'main_thermal_time_constant_s:=1.0',   # I^2t within a second (900 s by default)
    'encoder_stale_current_a:=20.0',       # a jammed drum also silences the encoder: keep that trip out of the
    #                                        I^2t case (at 3 A it trips after 0.25 s, before the I^2t)
    # the 1122's valid band for these cases: +-36.4 A. With the driver's default [0, 1] a broken wire's 0.0
    # reads as the -37.9 A rail and trips the peak after 4 readings instead (test_driver_trips.py,
    # main_at_sensor_rail): neutral either way
    'current_ratio_min:=0.02', 'current_ratio_max:=0.98',
    # the trips themselves: the current clamp (27 A) would hold the jammed drum's 34 A under the peak, and the
    # stale encoder would end it instead (the clamp's own tests: test_current_clamp.py)
    'main_clamp_current_a:=50.0',
)


def driver_status(w, after, where):
    for arr in reversed(w.messages['/diagnostics']):
        if stamp_to_s(arr.header.stamp) < after:
            break
        for s in arr.status:
            if s.name == '/winch_driver' and where(s):
                return s
    return None


def driver_rms_a(w, after):
    """The driver's I^2t state (RMS current, A) from its latest /diagnostics at or after `after`; inf if none."""
    st = driver_status(w, after, lambda s: any(kv.key == 'main_rms_current_a' for kv in s.values))
    return float(next(kv.value for kv in st.values if kv.key == 'main_rms_current_a')) if st else math.inf


def test_winch_faults_trip_the_driver(rig):
    """Drum jam (peak, I^2t), broken/shorted 1122 wire, InterfaceKit detach: each injected in the sim, the
    driver's fault bit on /winch/sensors, its cause on /diagnostics, neutral pulses received by the sim."""
    w, start = rig
    procs, cmd = start(*WINCH_FAULT_DRIVER_PARAMS)
    driver = procs[1]
    assert w.wait_for_message('/winch/sensors', 30.0, lambda m: m.encoder_events > 5), driver.output()[-2000:]
    # a ratio no InterfaceKit input can report is refused, naming it; nothing is injected
    resp = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_SENSOR_WIRE,
                                                                   active=True, value=1.5), 10.0)
    assert not resp.success and 'sensor_wire' in resp.message and '1.5' in resp.message and resp.active_faults == 0
    for name, fault, value, main_v, bit, words, band in WINCH_FAULTS:
        cmd.main_v, cmd.storage_v = main_v, 0.0
        t_rearm = time.time()
        # a re-arm is refused while the motor is still hot or the analog readings have not resumed: retried
        assert w.wait_for(lambda: w.call(EStop, '/winch_driver/estop', EStop.Request(rearm=True, origin='test'),
                                         10.0).success, 20.0), name
        assert w.wait_for_message('/winch/sensors', 30.0, lambda m, v=main_v, t1=t_rearm: m.fault_flags == 0
                                  and stamp_to_s(m.header.stamp) >= t1
                                  and abs(m.main_applied_voltage_v - v) < 0.5), \
            f'{name}: driver not following\n' + driver.output()[-2000:]
        # each case from a cool motor (the 1 s I^2t state after a 34 A peak is near the re-arm limit): a warm
        # start would let the I^2t pre-empt the peak count, and shorten the I^2t case
        t_cool = time.time()
        assert w.wait_for(lambda t1=t_cool: driver_rms_a(w, t1) < 3.0, 20.0), f'{name}: motor not cooling'
        t0 = time.time()
        resp = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=fault, active=True, value=value), 10.0)
        assert resp.success and resp.active_faults & fault, resp.message
        applied = w.wait_for_message('/sim/truth', 5.0, lambda m, f=fault, t1=t0: m.active_faults & f
                                     and stamp_to_s(m.header.stamp) >= t1)
        assert applied is not None
        sensors = w.wait_for_message('/winch/sensors', 10.0, lambda m, b=bit, t1=t0: m.fault_flags & b
                                     and stamp_to_s(m.header.stamp) >= t1)
        assert sensors is not None, f'{name}: no trip\n' + driver.output()[-2000:]
        t_fault = stamp_to_s(sensors.header.stamp)
        truth = truth_pulse(w, 1500.0, 5.0, after=t0)
        assert truth is not None, f'{name}: the sim did not get neutral'
        assert truth.active_faults & fault
        servo = next((m for m in w.messages['/hw/servo'] if stamp_to_s(m.header.stamp) >= t0
                      and m.main_pulse_us == 1500.0 and m.storage_pulse_us == 1500.0), None)
        assert servo is not None
        status = w.wait_for(lambda b=words, t1=t0: driver_status(w, t1, lambda st: b in st.message) is not None, 5.0)
        assert status, (name, [s.message for a in w.messages['/diagnostics'][-5:] for s in a.status])
        extra = ''
        if band is not None:
            peak = max(abs(m.main_current_a) for m in w.messages['/winch/sensors']
                       if t0 <= stamp_to_s(m.header.stamp) <= t_fault)
            assert band[0] < peak < band[1], (name, peak)
            extra = f' (main current up to {peak:.1f} A)'

        if fault == SimFault.Request.FAULT_DRUM_JAM:
            assert abs(truth.cable_speed_mps) < 1e-9           # the drum is held
        received = stamp_to_s(truth.header.stamp) - truth.pulse_age_s - t0
        print(f'{name}: injection request -> in effect in the sim <= {stamp_to_s(applied.header.stamp) - t0:.3f} s, '
              f'-> driver fault {t_fault - t0:.3f} s, -> neutral frame {stamp_to_s(servo.header.stamp) - t0:.3f} s, '
              f'-> neutral received by the sim <= {received:.3f} s{extra}')
        resp = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=fault, active=False), 10.0)
        assert resp.success and not resp.active_faults & fault, resp.message
    assert driver.alive() and procs[0].alive()
