"""The real `sim` executable over DDS and loopback UDP: MAVLink as the MP2028, the hardware seam, services."""
import math
import threading
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from mavlink_peer import Gcs, free_udp_port, mavlink
from rclpy.qos import QoSProfile
from std_srvs.srv import Trigger

from kite_common.qos import STREAM
from kite_common.timeutil import stamp_to_s
from kite_interfaces.msg import HwAnalog, HwEncoder, HwServo, SimTruth
from kite_interfaces.srv import SimFault

from helpers.procs import start_node
from helpers.ros import Watcher
from helpers.sim import release_held_flight

pytestmark = pytest.mark.integration
# a deep reader queue: on a loaded machine the watcher's Python thread may lag the DDS thread
DEEP = QoSProfile(depth=2000, reliability=STREAM.reliability, durability=STREAM.durability)
EVENT_RELEASED = SimTruth.EVENT_RELEASED
START_S = 40.0  # generous: the machine is shared


def fresh(watcher: Watcher, topic: str, timeout_s: float, where=lambda m: True):
    """The first message on topic arriving after this call that satisfies `where` (None at the deadline).

    Only new messages count (an old one may satisfy `where` too), and each is looked at once."""
    cursor = [watcher.count(topic)]
    found = []

    def pred():
        with watcher._lock:
            new = watcher.messages[topic][cursor[0]:]
        cursor[0] += len(new)
        found.extend(m for m in new if where(m))
        return bool(found)
    return found[0] if watcher.wait_for(pred, timeout_s) else None


class ServoFeed:
    """Publishes /hw/servo at the 50 Hz servo frame rate from a thread, as the driver's sim backend does."""

    def __init__(self, watcher: Watcher):
        self.pub = watcher.node.create_publisher(HwServo, '/hw/servo', STREAM)
        self.main_us, self.storage_us, self.engaged, self.running = 1500.0, 1500.0, True, False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while not self._stop.wait(0.02):
            if self.running:
                self.pub.publish(HwServo(main_pulse_us=self.main_us, storage_pulse_us=self.storage_us,
                                         engaged=self.engaged))

    def close(self):
        self._stop.set()
        self._thread.join(2)


@pytest.fixture(scope='module')
def sim():
    port = free_udp_port()
    gcs = Gcs(port)
    proc = start_node('kite_sim', 'sim', '-p', f'mavlink_url:=udpout:127.0.0.1:{port}', '-p', 'start_airborne:=true',
                      '-p', 'telemetry_rate_hz:=5.0')
    watcher = Watcher('sim_node_test')
    watcher.subscribe(SimTruth, '/sim/truth', DEEP)  # the 125 Hz seam only in its own test: less to keep up with
    watcher.subscribe(DiagnosticArray, '/diagnostics')
    feed = ServoFeed(watcher)
    try:
        assert fresh(watcher, '/sim/truth', START_S) is not None, proc.output()
        yield proc, watcher, gcs, feed
    finally:
        feed.close()
        watcher.close()
        rc = proc.stop(10.0)
        gcs.close()
        assert rc == 0, proc.output()


def reset(watcher):
    res = watcher.call(Trigger, '/sim/reset', Trigger.Request(), 20.0)
    assert res.success, res.message
    assert fresh(watcher, '/sim/truth', 20.0, where=lambda m: m.sim_time_s < 1.0 and not m.events
                                    & EVENT_RELEASED) is not None


def test_heartbeat_and_telemetry_decoded(sim):
    _, watcher, gcs, _ = sim
    hb = gcs.wait_for('HEARTBEAT', 20.0)
    assert hb is not None
    assert (hb.type, hb.autopilot, hb.get_srcSystem(), hb.get_srcComponent()) == (
        mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, 1, 1)
    for kind in ('ATTITUDE', 'VFR_HUD', 'GLOBAL_POSITION_INT', 'SYS_STATUS'):
        assert gcs.wait_for(kind, 15.0) is not None, kind
    # the rate by the autopilot's own clock (time_boot_ms), over eleven ATTITUDE messages
    gcs.messages.clear()
    assert gcs.wait_for('ATTITUDE', 15.0, where=lambda m: len(gcs.of('ATTITUDE')) >= 11) is not None
    atts = gcs.of('ATTITUDE')[:11]
    rate = 10 / ((atts[-1].time_boot_ms - atts[0].time_boot_ms) * 1e-3)
    assert 4.5 <= rate <= 5.5, rate
    # position: the glider's NED position around the home position, as /sim/truth had it at that moment
    gpi = gcs.wait_for('GLOBAL_POSITION_INT', 15.0)
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: stamp_to_s(m.header.stamp) > gpi.rx_wall_s)
    with watcher._lock:
        truth = min(watcher.messages['/sim/truth'][-500:], key=lambda m: abs(stamp_to_s(m.header.stamp)
                                                                              - gpi.rx_wall_s))
    assert abs(stamp_to_s(truth.header.stamp) - gpi.rx_wall_s) < 0.1
    north = math.radians(gpi.lat * 1e-7 - (-37.47)) * 6371000.0  # the plant's flat earth
    assert north == pytest.approx(truth.glider_position_m.x, abs=2.0)
    assert gpi.relative_alt * 1e-3 == pytest.approx(-truth.glider_position_m.z, abs=2.0)


def test_pitch_setpoint_changes_the_glider_pitch(sim):
    _, watcher, gcs, _ = sim
    reset(watcher)
    release_held_flight(watcher)   # the held airborne start ignores the pitch until the first drive pulse
    assert gcs.wait_for('HEARTBEAT', 10.0) is not None
    start = watcher.last('/sim/truth')
    target = start.pitch_rad + (math.radians(12.0) if start.pitch_rad < math.radians(8.0) else -math.radians(12.0))
    state = {}

    def stream():  # the bridge streams the set-point at >= 5 Hz
        if time.monotonic() - state.get('sent', 0.0) > 0.1:
            gcs.send_pitch(target)
            state['sent'] = time.monotonic()

    def holding():
        stream()
        now = watcher.last('/sim/truth')
        return abs(now.pitch_setpoint_rad - target) < 1e-6
    got = watcher.wait_for(holding, 20.0)
    assert got, 'the set-point never reached the autopilot'

    def moved():
        stream()
        now = watcher.last('/sim/truth')
        return abs(now.pitch_rad - start.pitch_rad) >= 0.5 * abs(target - start.pitch_rad)
    assert watcher.wait_for(moved, 20.0), (start.pitch_rad, target, watcher.last('/sim/truth').pitch_rad)
    # and the autopilot's telemetry says so too (older ATTITUDE messages may still be queued)
    att = gcs.wait_for('ATTITUDE', 15.0, step=stream,
                       where=lambda m: abs(m.pitch - start.pitch_rad) >= 0.5 * abs(target - start.pitch_rad))
    assert att is not None


def test_release_is_acknowledged_and_truth_shows_it(sim):
    _, watcher, gcs, _ = sim
    reset(watcher)
    assert gcs.wait_for('HEARTBEAT', 10.0) is not None
    gcs.send_servo(3)
    ack = gcs.wait_for('COMMAND_ACK', 10.0)
    assert ack is not None and ack.result == mavlink.MAV_RESULT_DENIED
    assert not watcher.last('/sim/truth').events & EVENT_RELEASED
    gcs.send_servo(9)
    ack = gcs.wait_for('COMMAND_ACK', 10.0)
    assert ack is not None and ack.command == mavlink.MAV_CMD_DO_SET_SERVO
    assert ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.events & EVENT_RELEASED) is not None
    reset(watcher)  # a reset restarts the scenario: the tether is whole again


def test_seam_encoder_events_analog_rate_and_pulses_in_truth(sim):
    _, watcher, _, feed = sim
    seam = Watcher('sim_node_seam')
    seam.subscribe(HwEncoder, '/hw/encoder', DEEP)
    seam.subscribe(HwAnalog, '/hw/analog', DEEP)
    try:
        check_seam(watcher, seam, feed)
    finally:
        seam.close()


def check_seam(watcher, seam, feed):
    reset(watcher)
    after_reset = time.time()  # the node stamps with the system clock of this machine
    feed.main_us, feed.storage_us, feed.engaged, feed.running = 1700.0, 1400.0, True, True
    seen = fresh(watcher, '/sim/truth', 20.0, where=lambda m: m.pulses_engaged and m.main_pulse_us == 1700.0
                                    and m.storage_pulse_us == 1400.0 and m.pulse_age_s < 0.1)
    assert seen is not None
    # 1700 us is +40 % of the battery: the Sabertooth applies it to the main motor
    driven = fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.main_voltage_v > 0.3 * m.battery_voltage_v)
    assert driven is not None, watcher.last('/sim/truth')
    n_enc0, n_an0 = seam.count('/hw/encoder'), seam.count('/hw/analog')
    first_analog = fresh(seam, '/hw/analog', 15.0, where=lambda m: stamp_to_s(m.header.stamp) > after_reset)
    assert first_analog is not None
    # a measurement window: 100 encoder events and 3 s of analog readings, by their own stamps
    assert watcher.wait_for(lambda: seam.count('/hw/encoder') - n_enc0 >= 100 and stamp_to_s(
        seam.last('/hw/analog').header.stamp) - stamp_to_s(first_analog.header.stamp) >= 3.0, 20.0)
    with seam._lock:
        analog = [m for m in seam.messages['/hw/analog'][n_an0:] if stamp_to_s(m.header.stamp) > after_reset]
        enc = [m for m in seam.messages['/hw/encoder'][n_enc0:] if stamp_to_s(m.header.stamp) > after_reset]
    assert len(enc) >= 50 and len(analog) >= 100, (len(enc), len(analog))
    span = stamp_to_s(analog[-1].header.stamp) - stamp_to_s(analog[0].header.stamp)
    rate = (len(analog) - 1) / span
    assert 0.7 * 125.0 <= rate <= 1.05 * 125.0, rate
    for a, b in zip(enc, enc[1:], strict=False):
        assert b.event_time_s - a.event_time_s >= 0.008 - 1e-9
        assert b.time_change_ms >= 8.0 - 1e-6
        assert b.position - a.position == b.position_change
    # the pulses drive the motor: positive pulse, pay-out, counts go up
    assert enc[-1].position > enc[0].position
    feed.main_us = 1600.0
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.main_pulse_us == 1600.0) is not None
    # no pulses: the Sabertooth stops driving, truth says so
    feed.engaged = False
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: not m.pulses_engaged
                                    and abs(m.main_voltage_v) < 0.5) is not None
    feed.engaged = True
    feed.running = False
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.pulse_age_s > 0.2
                                    and abs(m.main_voltage_v) < 0.5) is not None


def test_fault_injection_link_loss_and_refusals(sim):
    _, watcher, gcs, _ = sim
    reset(watcher)
    bad = watcher.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=3, active=True), 10.0)
    assert not bad.success and 'not one FAULT_* bit' in bad.message
    res = watcher.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_LINK_LOSS,
                                                                       active=True), 10.0)
    assert res.success and res.active_faults & SimFault.Request.FAULT_LINK_LOSS, res.message
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.active_faults & 8) is not None
    gcs.wait_for('NEVER', 0.5)  # discard what was already on its way (not a synchronisation)
    gcs.messages.clear()
    gcs.send_servo(9)
    assert gcs.wait_for('HEARTBEAT', 2.5) is None  # silent for more than two heartbeat periods
    assert not watcher.last('/sim/truth').events & EVENT_RELEASED  # input ignored
    res = watcher.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_LINK_LOSS,
                                                                       active=False), 10.0)
    assert res.success and not res.active_faults & 8
    assert gcs.wait_for('HEARTBEAT', 15.0) is not None


def test_diagnostics_report_the_step_schedule(sim):
    _, watcher, _, _ = sim

    def ours(arr):
        return any(s.name.endswith('sim') and any(kv.key == 'steps_on_schedule' for kv in s.values)
                   for s in arr.status)
    msg = fresh(watcher, '/diagnostics', 15.0, where=ours)
    assert msg is not None
    values = {kv.key: kv.value for s in msg.status if s.name.endswith('sim') for kv in s.values}
    assert int(values['steps_scheduled']) > 100
    assert int(values['steps_on_schedule']) + int(values['steps_late']) + int(values['steps_missed']) == \
        int(values['steps_scheduled'])



def test_every_fault_bit_reaches_the_plant_and_clears(sim):
    _, watcher, _, _ = sim
    reset(watcher)
    bits = [1 << i for i in range(8)]
    for bit in bits:
        res = watcher.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=bit, active=True, value=0.0,
                                                                           duration_s=0.0), 20.0)
        assert res.success and res.active_faults & bit, (bit, res.message)
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.active_faults == sum(bits)) is not None
    for bit in bits:
        res = watcher.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=bit, active=False), 20.0)
        assert res.success and not res.active_faults & bit, (bit, res.message)
    assert fresh(watcher, '/sim/truth', 15.0, where=lambda m: m.active_faults == 0) is not None
    reset(watcher)  # the cable break detached the tether


def test_parameters_at_run_time_refused_with_reason_or_applied(sim):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    _, watcher, gcs, _ = sim

    def set_param(name, value):
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return watcher.call(SetParameters, '/sim/set_parameters', req, 20.0).results[0]
    bad = set_param('telemetry_rate_hz', 500.0)
    assert not bad.successful and 'telemetry_rate_hz' in bad.reason
    assert not set_param('step_period_s', 0.005).successful  # read-only: the schedule is fixed at start
    assert set_param('telemetry_rate_hz', 10.0).successful
    try:
        gcs.messages.clear()
        gcs.wait_for('ATTITUDE', 15.0)  # the first may still be on the old schedule
        gcs.messages.clear()
        assert gcs.wait_for('ATTITUDE', 15.0, where=lambda m: len(gcs.of('ATTITUDE')) >= 11) is not None
        atts = gcs.of('ATTITUDE')[:11]
        assert 9.0 <= 10 / ((atts[-1].time_boot_ms - atts[0].time_boot_ms) * 1e-3) <= 11.0
    finally:
        assert set_param('telemetry_rate_hz', 5.0).successful
    assert fresh(watcher, '/diagnostics', 15.0) is not None  # the node carries on reporting
