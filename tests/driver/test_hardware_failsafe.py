"""The hardware dead-man (issue 19, item 1) with the fake phidget22: RCServo.enableFailsafe on both servo
channels, resetFailsafe on every frame, a board that refuses it, and the driver's own frame watchdog thread
against a setTargetPosition that hangs. The SIGKILL of a driver process is test_failsafe_processes.py."""
import os
import sys
import threading
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))

import fake_phidget22 as fake  # noqa: E402
from test_phidget_backend import Sink, feed, servo, settings  # noqa: E402

from kite_model.contract import FAULT_COMMAND_STALE, FAULT_DEVICE_DETACHED  # noqa: E402
from kite_winch_driver.backends.base import BackendError  # noqa: E402
from kite_winch_driver.backends.phidget import PhidgetBackend  # noqa: E402
from kite_winch_driver.core import DriverCore  # noqa: E402
from kite_winch_driver.safety_settings import SafetySettings  # noqa: E402

from helpers.procs import wait_for  # noqa: E402

FRAME_S = 0.02
LOAD_S = 0.05      # scheduling allowance on this shared 2-core machine (the figures are printed)


@pytest.fixture(autouse=True)
def fresh_world():
    fake.world.reset()
    yield fake.world
    fake.world.reset()


def test_the_fake_names_and_codes_are_the_real_librarys():
    from Phidget22.Devices.RCServo import RCServo
    from Phidget22.ErrorCode import ErrorCode
    from Phidget22.ErrorEventCode import ErrorEventCode
    for name in ('enableFailsafe', 'resetFailsafe', 'getMinFailsafeTime', 'getMaxFailsafeTime', 'setTargetPosition',
                 'getDeviceVersion', 'getDeviceName', 'getDeviceSKU'):
        assert hasattr(RCServo, name) and hasattr(fake.RCServo, name), name
    for code in ('EPHIDGET_UNSUPPORTED', 'EPHIDGET_FAILSAFE', 'EPHIDGET_NOTATTACHED', 'EPHIDGET_NOTCONFIGURED'):
        assert getattr(ErrorCode, code) == getattr(fake.ErrorCode, code), code
    assert ErrorEventCode.EEPHIDGET_FAILSAFE == fake.ErrorEventCode.EEPHIDGET_FAILSAFE == 4108
    real = RCServo()
    with pytest.raises(Exception) as err:        # unattached, as the fake: code 52
        real.enableFailsafe(150)
    assert err.value.code == 52
    real.close()


class ManualClock:
    """The devices' clock, moved by the test: the fake's timer thread judges the failsafe by it alone."""

    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_the_fake_failsafe_disengages_when_resets_stop_and_refuses_until_reopened(monkeypatch):
    clock = ManualClock()
    monkeypatch.setattr(fake.world, 'clock', clock)
    fake.world.plug(98473, 'RCServo')
    ch = fake.RCServo()
    ch.setDeviceSerialNumber(98473)
    ch.setChannel(3)
    errors = []
    ch.setOnErrorHandler(lambda c, code, text: errors.append(code))
    ch.openWaitForAttachment(100)
    ch.setTargetPosition(90.0)
    ch.setEngaged(True)
    ch.enableFailsafe(100)
    for _ in range(10):                           # reset every 90 ms of the devices' clock: it holds
        clock.t += 0.09
        ch.setTargetPosition(100.0)               # (does not reset the timer: the library says so)
        ch.resetFailsafe()
    t_reset = clock.t
    clock.t = t_reset + 0.0999
    ticks = fake.world.ticks
    assert wait_for(lambda: fake.world.ticks >= ticks + 2, 5.0)   # the timer thread looked at the clock ...
    assert ch.getEngaged() and errors == []       # ... and a failsafe time not yet out does not fire
    clock.t = t_reset + 0.1
    assert wait_for(lambda: not ch.getEngaged(), 5.0)
    fired = next(t for t, what, _ in ch.events if what == 'failsafe')
    assert fired - t_reset == pytest.approx(0.1) and ch.pulse_us() is None
    assert errors == [fake.ErrorEventCode.EEPHIDGET_FAILSAFE]
    with pytest.raises(fake.PhidgetException) as err:
        ch.setTargetPosition(90.0)
    assert err.value.code == fake.ErrorCode.EPHIDGET_FAILSAFE
    ch.close()
    ch.openWaitForAttachment(100)                 # reopened: usable, no failsafe until enabled again
    ch.setTargetPosition(90.0)
    with pytest.raises(fake.PhidgetException) as err:
        ch.resetFailsafe()
    assert err.value.code == fake.ErrorCode.EPHIDGET_NOTCONFIGURED


def test_configure_enables_the_failsafe_on_both_servo_channels_and_each_write_resets_it():
    fake.world.plug_prototype()
    fake.world.min_failsafe_ms = 120
    b = PhidgetBackend(lib=fake)
    b.configure(settings(hardware_failsafe_s=0.1), Sink())
    for ch in (servo(3), servo(4)):
        assert ch._failsafe_ms == 120                               # raised to the board's minimum
    rep = b.report()
    assert rep['hardware_failsafe'].startswith('on: 120 ms')
    assert 'outside the board' in rep['hardware_failsafe.servo_main']
    assert 'PhidgetAdvancedServo 8-Motor (1061) serial 98473 firmware 300' in rep['device.servo_main']
    b.activate()
    resets = sum(1 for e in servo(3).events if e[1] == 'reset')
    b.write(1600.0, 1500.0)
    assert sum(1 for e in servo(3).events if e[1] == 'reset') == resets + 1
    b.close()


def test_a_board_that_refuses_the_failsafe_is_named_and_blocks_activation_when_required():
    fake.world.plug_prototype()
    fake.world.failsafe_unsupported = True
    b = PhidgetBackend(lib=fake)
    b.configure(settings(require_hardware_failsafe=True), Sink())       # configure succeeds: preflight can look
    status = b.report()['hardware_failsafe']
    assert status.startswith('OFF') and 'refuses RCServo.enableFailsafe (PhidgetException 20 (Operation Not ' \
                                       'Supported))' in status and 'AdvancedServo 1061 serial 98473' in status
    assert 'channel 3) refuses' in status and 'channel 4) refuses' in status     # both channels named
    with pytest.raises(BackendError) as err:
        b.activate()
    assert 'require_hardware_failsafe is true' in str(err.value) and 'refuses RCServo.enableFailsafe' in str(err.value)
    assert servo(3).pulse_us() is None                               # not engaged
    b.close()
    b = PhidgetBackend(lib=fake)
    b.configure(settings(require_hardware_failsafe=False), Sink())   # allowed by the operator: runs, says OFF
    b.activate()
    assert servo(3).pulse_us() == 1500.0 and b.report()['hardware_failsafe'].startswith('OFF')
    b.close()


class FrameLoop:
    """The driver's frames at 20 ms on a thread of their own (as the executor would), commands armed."""

    def __init__(self, core, main_v=6.0):
        self.core, self.main_v = core, main_v
        self.run, self.last_done = True, None
        self.thread = threading.Thread(target=self._loop, daemon=True)
        self.seq = 0

    def _loop(self):
        nxt = time.monotonic()
        while self.run:
            self.seq += 1
            self.core.command(self.main_v, 0.0, True, self.seq)
            self.core.frame()
            self.last_done = time.monotonic()
            nxt += FRAME_S
            time.sleep(max(0.0, nxt - time.monotonic()))


def _rig(**over):
    fake.world.plug_prototype()
    backend = PhidgetBackend(lib=fake)
    core = DriverCore(backend, SafetySettings(**over))
    backend.configure(settings(**{k: v for k, v in over.items() if k in ('hardware_failsafe_s',)}), core)
    core.activate()
    sensors = threading.Event()

    def readings():                                   # the InterfaceKit at 125 Hz (a winch at rest)
        from test_phidget_backend import Clock
        clock = Clock()
        while not sensors.is_set():
            feed(core, clock, main_a=0.0, n=1)
            time.sleep(0.008)
    threading.Thread(target=readings, daemon=True).start()
    return backend, core, sensors


def test_a_hung_set_target_position_is_answered_by_the_frame_watchdog_thread_with_neutral():
    backend, core, sensors = _rig(hardware_failsafe_s=1.0)     # the board's failsafe later: the watchdog first
    loop = FrameLoop(core)
    loop.thread.start()
    try:
        assert _wait(lambda: (servo(3).pulse_us() or 0) > 1600.0, 5.0), 'never armed'
        release = threading.Event()
        servo(3).hang_next_target(release)
        assert _wait(lambda: any(e[1] == 'hung' for e in servo(3).events), 2.0)
        t_hung = next(t for t, what, _ in servo(3).events if what == 'hung')
        assert _wait(lambda: servo(3).pulse_us() == 1500.0 and servo(4).pulse_us() == 1500.0, 2.0)
        t_neutral = next(t for t, what, v in servo(3).events if what == 'target' and v == 1500.0 and t > t_hung)
        last_frame = max(t for t, what, v in servo(3).events if what == 'target' and t < t_hung)
        gap = t_neutral - last_frame
        print(f'hung setTargetPosition: neutral {1000 * gap:.1f} ms after the last frame written, '
              f'{1000 * (t_neutral - t_hung):.1f} ms after the call hung (bound 100 ms + one 20 ms frame; load '
              f'{os.getloadavg()[0]:.1f})')
        assert gap <= core.safety.settings.frame_watchdog_s + FRAME_S + LOAD_S
        assert core.safety.faults & FAULT_COMMAND_STALE and 'servo frames stopped' in core.safety.cause
        release.set()                                            # the hung call completes with its stale pulse
        assert _wait(lambda: servo(3).events[-1][1] == 'target' and servo(3).events[-1][2] == 1500.0, 2.0)
        stale = [v for t, what, v in servo(3).events if what == 'target' and t > t_neutral and v != 1500.0]
        assert all(v > 1500.0 for v in stale) and servo(3).pulse_us() == 1500.0   # overwritten at once
    finally:
        loop.run = False
        sensors.set()
        loop.thread.join(2.0)
        core.deactivate()
        backend.close()


def test_frames_that_stop_let_the_board_failsafe_fire_and_the_driver_reopens_the_channel():
    # 0.3 s: a loop stalled by this machine's load must not let it fire before the frames stop on purpose
    backend, core, sensors = _rig(hardware_failsafe_s=0.3, frame_watchdog_s=0.5)
    loop = FrameLoop(core)
    loop.thread.start()
    try:
        main = servo(3)                                          # the channel object (closed and reopened below)
        assert _wait(lambda: (main.pulse_us() or 0) > 1600.0, 5.0), 'never armed'
        loop.run = False                                         # the frames stop (a stalled executor)
        loop.thread.join(2.0)
        t_stop = loop.last_done
        assert _wait(lambda: any(e[1] == 'failsafe' for e in main.events), 2.0)
        fired = next(t for t, what, _ in main.events if what == 'failsafe')
        print(f'board failsafe: fired {1000 * (fired - t_stop):.1f} ms after the last frame (failsafe 300 ms)')
        assert fired - t_stop <= 0.3 + FRAME_S + LOAD_S
        assert _wait(lambda: core.safety.faults & FAULT_DEVICE_DETACHED, 2.0)
        assert 'hardware failsafe fired' in core.safety.cause
        # reopened: its failsafe enabled again, engaged at neutral
        assert _wait(lambda: main._failsafe_ms == 300 and main.pulse_us() == 1500.0, 3.0)
        assert _wait(lambda: core.rearm('test')[0], 3.0)
    finally:
        sensors.set()
        core.deactivate()
        backend.close()


def _wait(predicate, timeout_s):
    return wait_for(predicate, timeout_s, poll_s=0.002)
