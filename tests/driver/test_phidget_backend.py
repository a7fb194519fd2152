"""The phidget backend against a fake of the phidget22 classes (tests/driver/fake_phidget22), and the real library."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

import fake_phidget22 as fake  # noqa: E402

from kite_common.params import check  # noqa: E402
from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage  # noqa: E402
from kite_winch_driver import safety as S  # noqa: E402
from kite_winch_driver.backends.base import BackendError  # noqa: E402
from kite_winch_driver.backends.phidget import PARAMS, PhidgetBackend  # noqa: E402
from kite_winch_driver.core import DriverCore  # noqa: E402


def settings(**over):
    s = {p.name: p.default for p in PARAMS}
    # a slow test loop must not run into the board's failsafe (test_hardware_failsafe.py tests it)
    s.update(attach_timeout_ms=200, hardware_failsafe_s=5.0)
    s.update(over)
    return s


class Sink:
    def __init__(self):
        self.encoder, self.analog, self.devices = [], [], []

    def on_encoder(self, *a):
        self.encoder.append(a)

    def on_analog(self, *a):
        self.analog.append(a)

    def on_device(self, device, attached, cause=''):
        self.devices.append((device, attached, cause))


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


@pytest.fixture(autouse=True)
def fresh_world():
    fake.world.reset()
    yield fake.world
    fake.world.reset()


def servo(channel):
    return fake.world.channel(fake.RCServo, 98473, channel)


def feed(core_or_none, clock, main_a=0.0, battery_v=24.0, n=1):
    enc = fake.world.channel(fake.Encoder, 54757, 0)
    main = fake.world.channel(fake.VoltageRatioInput, 84416, 0)
    storage = fake.world.channel(fake.VoltageRatioInput, 84416, 1)
    batt = fake.world.channel(fake.VoltageInput, 84416, 2)
    for k in range(n):
        clock.t += 0.008
        wobble = 0.1 * (k % 3 - 1)          # a working 1122 is noisy: a frozen reading would be a stuck sensor
        storage.fire(ratio_from_1122_current(0.0 + wobble))
        batt.fire(sensor_v_from_1135_voltage(battery_v))
        main.fire(ratio_from_1122_current(main_a + wobble))
        enc.fire(12, 8.0)


def test_parameter_specs_have_ranges():
    assert check(next(p for p in PARAMS if p.name == 'encoder_data_interval_ms'), 4) is not None
    assert {p.name for p in PARAMS} >= {'encoder_serial', 'ifkit_serial', 'servo_serial', 'servo_main_channel'}


def test_configure_fails_clearly_when_nothing_attaches():
    b = PhidgetBackend(lib=fake)
    with pytest.raises(BackendError) as err:
        b.configure(settings(), Sink())
    msg = str(err.value)
    assert 'HighSpeed Encoder 1047 serial 54757' in msg and 'did not attach within 200 ms' in msg
    assert 'PhidgetException 3 (Timed Out)' in msg and 'libusb' in msg
    assert not any(ch.getIsOpen() for ch in fake.world.opened)


def test_configure_names_the_missing_servo_and_closes_the_rest():
    fake.world.plug(54757, 'Encoder')
    fake.world.plug(84416, 'VoltageRatioInput', 'VoltageInput')
    with pytest.raises(BackendError, match=r'AdvancedServo 1061 serial 98473 channel 3\) did not attach'):
        PhidgetBackend(lib=fake).configure(settings(), Sink())
    assert fake.world.opened and not any(ch.getIsOpen() for ch in fake.world.opened)


def test_bad_data_interval_refused_by_the_device_is_a_clear_error():
    fake.world.plug_prototype()
    with pytest.raises(BackendError, match=r'encoder .*set up: PhidgetException 21 \(Invalid Argument\)'):
        PhidgetBackend(lib=fake).configure(settings(encoder_data_interval_ms=4), Sink())


def test_configure_activate_sets_up_channels_and_engages_at_neutral():
    fake.world.plug_prototype()
    b = PhidgetBackend(lib=fake)
    sink = Sink()
    b.configure(settings(), sink)
    main, storage = servo(3), servo(4)
    assert main.pulse_us() is None                          # not engaged before activate
    assert not main.getSpeedRampingState()
    assert fake.world.channel(fake.VoltageRatioInput, 84416, 0)._sensorType == 11222  # SENSOR_TYPE_1122_DC
    assert fake.world.channel(fake.VoltageInput, 84416, 2)._sensorType == 11350       # SENSOR_TYPE_1135
    assert fake.world.channel(fake.Encoder, 54757, 0).getDataInterval() == 8
    b.activate()
    assert main.pulse_us() == 1500.0 and storage.pulse_us() == 1500.0
    b.write(1625.0, 1400.0)
    assert main.pulse_us() == pytest.approx(1625.0) and storage.pulse_us() == pytest.approx(1400.0)
    b.close()
    assert not main.getIsOpen()


def test_sensor_events_reach_the_sink_raw_and_accumulated():
    fake.world.plug_prototype()
    b = PhidgetBackend(lib=fake)
    sink = Sink()
    b.configure(settings(), sink)
    enc = fake.world.channel(fake.Encoder, 54757, 0)
    enc.fire(10, 8.0)
    enc.fire(-3, 8.5)
    # the position on opening (0), then the accumulated changes
    assert sink.encoder == [(0, 0, 0.0, 0.0), (10, 10, 8.0, 0.008), (7, -3, 8.5, pytest.approx(0.0165))]
    main = fake.world.channel(fake.VoltageRatioInput, 84416, 0)
    main.fire(0.6)
    assert sink.analog == []                     # storage and battery have not reported yet
    fake.world.channel(fake.VoltageRatioInput, 84416, 1).fire(0.5)
    fake.world.channel(fake.VoltageInput, 84416, 2).fire(4.134)
    main.fire(0.61)
    assert sink.analog == [(0.61, 0.5, 4.134)]


def test_detach_while_active_drives_neutral_and_raises_the_fault():
    fake.world.plug_prototype()
    clock = Clock()
    faults = []
    b = PhidgetBackend(lib=fake)
    core = DriverCore(b, clock=clock, on_fault=lambda bit, cause: faults.append((bit, cause)))
    b.configure(settings(), core)
    core.activate()
    feed(core, clock, n=3)
    core.command(6.0, 3.0, True, 1)
    for i in range(30):
        feed(core, clock, n=2)
        clock.t += 0.004
        core.command(6.0, 3.0, True, i + 2)
        core.frame()
    assert servo(3).pulse_us() == pytest.approx(1625.0) and servo(4).pulse_us() == pytest.approx(1562.5)
    # the InterfaceKit goes away: both drives neutral at once, no waiting for the next frame
    fake.world.unplug(84416)
    assert servo(3).pulse_us() == 1500.0 and servo(4).pulse_us() == 1500.0
    assert faults and faults[0][0] == S.DEVICE_DETACHED and 'InterfaceKit 84416' in faults[0][1]
    assert 'detached' in core.safety.cause
    # the servo board itself goes away: writes do not raise, the fault names it
    fake.world.plug(84416, 'VoltageRatioInput', 'VoltageInput')
    fake.world.unplug(98473)
    out = core.frame()
    assert out.main_pulse_us == 1500.0 and out.faults & S.DEVICE_DETACHED
    assert any('AdvancedServo 1061 serial 98473' in d for d in core.safety.devices.detached.values())
    ok, msg, _ = core.rearm('test')
    assert not ok and '98473' in msg
    # plugged back: re-set-up by the attach handler (pulse limits, neutral, engaged) and rearmable
    fake.world.plug(98473, 'RCServo')
    assert servo(3).pulse_us() == 1500.0 and not servo(3).getSpeedRampingState()
    feed(core, clock, n=2)
    ok, msg, faults_after = core.rearm('test')
    assert ok, msg
    assert faults_after == S.NOT_ARMED


def test_stale_encoder_with_current_flowing_through_the_core():
    fake.world.plug_prototype()
    clock = Clock()
    b = PhidgetBackend(lib=fake)
    core = DriverCore(b, clock=clock)
    b.configure(settings(), core)
    core.activate()
    main = fake.world.channel(fake.VoltageRatioInput, 84416, 0)
    feed(core, clock, n=3)
    for i in range(40):                          # current flows, no encoder events
        clock.t += 0.01
        fake.world.channel(fake.VoltageRatioInput, 84416, 1).fire(0.5)
        fake.world.channel(fake.VoltageInput, 84416, 2).fire(sensor_v_from_1135_voltage(24.0))
        main.fire(ratio_from_1122_current(10.0))
        core.command(6.0, 0.0, True, i)
        core.frame()
    assert core.safety.faults & S.ENCODER_STALE and servo(3).pulse_us() == 1500.0


def test_real_phidget22_raises_code_3_without_a_device():
    """The same configure against the real library on this machine (no Phidgets plugged in)."""
    pytest.importorskip('Phidget22')
    b = PhidgetBackend()
    with pytest.raises(BackendError, match=r'did not attach within 200 ms \(PhidgetException 3 \(Timed Out\)\)'):
        b.configure(settings(), Sink())


def test_write_to_an_unattached_servo_reports_code_52_without_raising():
    fake.world.plug_prototype()
    b = PhidgetBackend(lib=fake)
    sink = Sink()
    b.configure(settings(), sink)
    b.activate()
    fake.world.unplug(98473)
    sink.devices.clear()
    b.write(1600.0, 1500.0)                          # must not raise
    assert any(not attached and 'PhidgetException 52 (Device not Attached)' in cause
               for _, attached, cause in sink.devices)
    b.go_safe()                                      # never raises either
    b.close()


def test_fake_matches_the_real_library_error_codes():
    """The codes the fake raises are the real library's for the same calls (no device on this machine)."""
    real = pytest.importorskip('Phidget22.Devices.RCServo')
    from Phidget22.PhidgetException import PhidgetException
    for lib_servo, exc_type in ((real.RCServo(), PhidgetException), (fake.RCServo(), fake.PhidgetException)):
        lib_servo.setDeviceSerialNumber(98473)
        lib_servo.setChannel(3)
        with pytest.raises(exc_type) as err:
            lib_servo.setTargetPosition(1500.0)
        assert err.value.code == 52 and err.value.description == 'Device not Attached'
        with pytest.raises(exc_type) as err:
            lib_servo.openWaitForAttachment(100)
        assert err.value.code == 3 and err.value.description == 'Timed Out'
        assert not lib_servo.getIsOpen()
        lib_servo.close()
