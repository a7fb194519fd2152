"""A fake of the phidget22 classes the phidget backend uses, behaving like the library without hardware.

Faithful to phidget22 1.x where the backend depends on it: the same class, method and constant names;
handlers registered before open; openWaitForAttachment raises PhidgetException code 3
(EPHIDGET_TIMEOUT) when no matching device is present; any call on an unattached channel raises
code 52 (EPHIDGET_NOTATTACHED); out-of-range arguments raise code 21 (EPHIDGET_INVALIDARG); the attach
handler runs before openWaitForAttachment returns; a detach calls the detach handler and later calls
raise 52. `world` is the test's hand on the devices: plug, unplug, fire events.

RCServo's failsafe as the library documents it (Phidget22/Devices/RCServo.py, the Failsafe Guide):
enableFailsafe(ms) starts a recurring timer that resetFailsafe() and the listed setters (setEngaged,
setMin/MaxPosition, setMin/MaxPulseWidth, setSpeedRampingState, setAcceleration, setVelocityLimit,
setVoltage -- not setTargetPosition) reload; when it runs out the channel disengages (no pulses), fires the
error event EEPHIDGET_FAILSAFE (4108) and refuses every further command with EPHIDGET_FAILSAFE (59) until it
is closed and reopened. `world.failsafe_unsupported` makes enableFailsafe raise EPHIDGET_UNSUPPORTED (20), as
a board or firmware without the feature does; `RCServo.hang_next_target(event)` makes the next
setTargetPosition block until the event is set (a call that hangs). The timer runs on a thread of the
"devices" (world.clock, time.monotonic); with FAKE_PHIDGET22_DEVICE set (bench.py) every servo command is
mirrored to a device process, whose failsafe outlives the process that commands it (a SIGKILL test).
"""
from __future__ import annotations

import os
import threading
import time
from typing import Dict, List, Optional


class ErrorCode:
    EPHIDGET_OK = 0
    EPHIDGET_TIMEOUT = 3
    EPHIDGET_UNSUPPORTED = 20
    EPHIDGET_INVALIDARG = 21
    EPHIDGET_UNKNOWNVAL = 51
    EPHIDGET_NOTATTACHED = 52
    EPHIDGET_NOTCONFIGURED = 57
    EPHIDGET_FAILSAFE = 59

    _NAMES = {3: ('EPHIDGET_TIMEOUT', 'Timed Out'), 20: ('EPHIDGET_UNSUPPORTED', 'Operation Not Supported'),
              21: ('EPHIDGET_INVALIDARG', 'Invalid Argument'), 51: ('EPHIDGET_UNKNOWNVAL', 'Unknown or Invalid Value'),
              52: ('EPHIDGET_NOTATTACHED', 'Device not Attached'),
              57: ('EPHIDGET_NOTCONFIGURED', 'Not Configured'), 59: ('EPHIDGET_FAILSAFE', 'Failsafe Triggered')}

    @classmethod
    def getName(cls, val):
        return cls._NAMES.get(val, ('<invalid ErrorCode>', ''))[0]


class ErrorEventCode:
    EEPHIDGET_FAILSAFE = 4108


class PhidgetException(Exception):
    def __init__(self, code, details=''):
        self.code = code
        self.description = ErrorCode._NAMES.get(code, ('', 'Unknown Error'))[1]
        self.details = details

    def __str__(self):
        return 'PhidgetException 0x%02x (%s)\n%s' % (self.code, self.description, self.details)


class VoltageRatioSensorType:
    SENSOR_TYPE_VOLTAGERATIO = 0
    SENSOR_TYPE_1122_AC = 11221
    SENSOR_TYPE_1122_DC = 11222


class VoltageSensorType:
    SENSOR_TYPE_VOLTAGE = 0
    SENSOR_TYPE_1135 = 11350


# what getDeviceName / getDeviceSKU / getDeviceVersion answer per channel class (the prototype's boards;
# the versions are made up)
DEVICE_INFO = {'Encoder': ('PhidgetEncoder HighSpeed 4-input', '1047', 300),
               'VoltageRatioInput': ('PhidgetInterfaceKit 8/8/8', '1018', 900),
               'VoltageInput': ('PhidgetInterfaceKit 8/8/8', '1018', 900),
               'RCServo': ('PhidgetAdvancedServo 8-Motor', '1061', 300)}


class World:
    """The USB bus: which devices are plugged in, and the channels the code has opened."""

    def __init__(self):
        self.devices: Dict[int, List[str]] = {}   # serial -> channel class names present
        self.opened: List['Phidget'] = []
        self.open_calls = 0
        self.clock = time.monotonic
        self.failsafe_unsupported = False
        self.min_failsafe_ms, self.max_failsafe_ms = 100, 30000   # assumed for the 1061: read yours at configure
        self.remote = None                        # bench.Remote when FAKE_PHIDGET22_DEVICE is set
        self._timer: Optional[threading.Thread] = None
        self._lock = threading.Lock()
        self.ticks = 0                            # the timer thread's looks at the channels (tests wait on it)

    def reset(self):
        self.devices.clear()
        self.opened.clear()
        self.open_calls = 0
        self.failsafe_unsupported = False
        self.min_failsafe_ms, self.max_failsafe_ms = 100, 30000

    def start_failsafe_clock(self) -> None:
        """The devices' own timer (1 ms ticks): each enabled RCServo failsafe runs out without its resets."""
        with self._lock:
            if self._timer is None:
                self._timer = threading.Thread(target=self._tick, name='fake-phidget-failsafe', daemon=True)
                self._timer.start()

    def _tick(self) -> None:
        while True:
            time.sleep(0.001)
            now = self.clock()
            for ch in list(self.opened):
                if isinstance(ch, RCServo):
                    ch._check_failsafe(now)
            self.ticks += 1

    def plug(self, serial: int, *classes: str) -> None:
        self.devices[serial] = list(classes)
        for ch in self.opened:
            if ch._isOpen and not ch._attached and ch._matches(self):
                ch._attach()

    def unplug(self, serial: int) -> None:
        self.devices.pop(serial, None)
        for ch in self.opened:
            if ch._attached and ch._serial == serial:
                ch._detach()

    def channel(self, cls: type, serial: int, channel: int) -> Optional['Phidget']:
        for ch in self.opened:
            if type(ch) is cls and ch._serial == serial and ch._channel == channel and ch._isOpen:
                return ch
        return None

    def plug_prototype(self):
        """The thesis's three devices (serials from 8.7)."""
        self.plug(54757, 'Encoder')
        self.plug(84416, 'VoltageRatioInput', 'VoltageInput')
        self.plug(98473, 'RCServo')


world = World()


class Phidget:
    _CLASS = ''

    def __init__(self):
        self._serial = -1
        self._channel = -1
        self._hubPort = -1
        self._isOpen = False
        self._attached = False
        self._Attach = self._Detach = self._Error = None

    # addressing, allowed before open
    def setDeviceSerialNumber(self, serial):
        self._serial = int(serial)

    def getDeviceSerialNumber(self):
        self._need_attached()
        return self._serial

    def setChannel(self, channel):
        self._channel = int(channel)

    def getChannel(self):
        return self._channel

    def setHubPort(self, port):
        self._hubPort = int(port)

    def setOnAttachHandler(self, handler):
        self._Attach = handler

    def setOnDetachHandler(self, handler):
        self._Detach = handler

    def setOnErrorHandler(self, handler):
        self._Error = handler

    def getAttached(self):
        return self._attached

    def getIsOpen(self):
        return self._isOpen

    def _matches(self, w: World) -> bool:
        if self._serial >= 0:
            return self._CLASS in w.devices.get(self._serial, [])
        return any(self._CLASS in classes for classes in w.devices.values())

    def openWaitForAttachment(self, timeout):
        world.open_calls += 1
        self._isOpen = True
        if self not in world.opened:
            world.opened.append(self)
        if not self._matches(world):
            # the real library keeps the channel open (matching continues) but raises after the timeout
            self._isOpen = False
            raise PhidgetException(ErrorCode.EPHIDGET_TIMEOUT,
                                   'No Phidgets were detected at all. Make sure your device is attached.')
        self._attach()

    def open(self):
        self._isOpen = True
        if self not in world.opened:
            world.opened.append(self)
        if self._matches(world):
            self._attach()

    def close(self):
        if self._attached:
            self._detach()
        self._isOpen = False
        self._on_close()

    def _on_close(self):
        pass

    def getDeviceName(self):
        self._need_attached()
        return DEVICE_INFO[self._CLASS][0]

    def getDeviceSKU(self):
        self._need_attached()
        return DEVICE_INFO[self._CLASS][1]

    def getDeviceVersion(self):
        self._need_attached()
        return DEVICE_INFO[self._CLASS][2]

    def _attach(self):
        if self._serial < 0:
            self._serial = next(s for s, c in world.devices.items() if self._CLASS in c)
        self._attached = True
        if self._Attach:
            self._Attach(self)

    def _detach(self):
        self._attached = False
        self._on_detach()
        if self._Detach:
            self._Detach(self)

    def _on_detach(self):
        pass

    def _need_attached(self):
        if not self._attached:
            raise PhidgetException(ErrorCode.EPHIDGET_NOTATTACHED)

    def _need_range(self, value, lo, hi):
        if not lo <= value <= hi:
            raise PhidgetException(ErrorCode.EPHIDGET_INVALIDARG, f'Value must be in range: {lo} - {hi}.')


class Encoder(Phidget):
    _CLASS = 'Encoder'

    def __init__(self):
        super().__init__()
        self._PositionChange = None
        self._dataInterval = 8
        self._position = 0

    def setOnPositionChangeHandler(self, handler):
        self._PositionChange = handler

    def setDataInterval(self, interval):
        self._need_attached()
        self._need_range(interval, 8, 1000)      # HighSpeed Encoder 1047: 8 ms minimum
        self._dataInterval = interval

    def getDataInterval(self):
        self._need_attached()
        return self._dataInterval

    def getPosition(self):
        self._need_attached()
        return self._position

    def fire(self, position_change: int, time_change_ms: float, index_triggered: bool = False):
        """Test hook: the device reports a PositionChange."""
        if not self._attached:
            return
        self._position += position_change
        if self._PositionChange:
            self._PositionChange(self, position_change, time_change_ms, index_triggered)


class _Analog(Phidget):
    def __init__(self):
        super().__init__()
        self._SensorChange = None
        self._dataInterval = 8
        self._sensorType = 0

    def setOnSensorChangeHandler(self, handler):
        self._SensorChange = handler

    def setDataInterval(self, interval):
        self._need_attached()
        self._need_range(interval, 1, 60000)
        self._dataInterval = interval

    def setSensorType(self, sensor_type):
        self._need_attached()
        self._sensorType = sensor_type


class VoltageRatioInput(_Analog):
    _CLASS = 'VoltageRatioInput'

    def __init__(self):
        super().__init__()
        self._ratio = None
        self._VoltageRatioChange = None

    def setOnVoltageRatioChangeHandler(self, handler):
        self._VoltageRatioChange = handler

    def getVoltageRatio(self):
        self._need_attached()
        if self._ratio is None:
            raise PhidgetException(ErrorCode.EPHIDGET_UNKNOWNVAL)
        return self._ratio

    def fire(self, ratio: float):
        """Test hook: a new reading; SensorChange fires (a sensor type is set), else VoltageRatioChange."""
        if not self._attached:
            return
        self._ratio = ratio
        if self._sensorType == VoltageRatioSensorType.SENSOR_TYPE_1122_DC and self._SensorChange:
            self._SensorChange(self, ratio / 0.0132 - 37.8787, None)
        elif self._sensorType == 0 and self._VoltageRatioChange:
            self._VoltageRatioChange(self, ratio)


class VoltageInput(_Analog):
    _CLASS = 'VoltageInput'

    def __init__(self):
        super().__init__()
        self._voltage = None

    def getVoltage(self):
        self._need_attached()
        if self._voltage is None:
            raise PhidgetException(ErrorCode.EPHIDGET_UNKNOWNVAL)
        return self._voltage

    def fire(self, volts: float):
        if not self._attached:
            return
        self._voltage = volts
        if self._sensorType == VoltageSensorType.SENSOR_TYPE_1135 and self._SensorChange:
            self._SensorChange(self, (volts - 2.5) / 0.0681, None)


from fake_phidget22.rcservo import RCServo  # noqa: E402,F401  (after Phidget and world: it uses them)

if any(os.environ.get(k) for k in ('FAKE_PHIDGET22_BENCH', 'FAKE_PHIDGET22_DEVICE', 'FAKE_PHIDGET22_FAILSAFE')):
    from fake_phidget22 import bench as _bench  # noqa: E402  (a driver process on the fake: devices, readings)
    _bench.install(world)
