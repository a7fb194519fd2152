"""The phidget backend: the field prototype's Phidgets through the phidget22 library (thesis 8.7, App. 1).

- HighSpeed Encoder 1047 (serial 54757): Encoder channel, PositionChange events every data interval.
- InterfaceKit 8/8/8 (serial 84416): two VoltageRatioInput channels with SENSOR_TYPE_1122_DC (main and
  storage current) and a VoltageInput with SENSOR_TYPE_1135 (battery). The raw ratio / volts are read
  and converted by kite_winch_driver.conversions, as the sim backend does.
- AdvancedServo 1061 (serial 98473): RCServo channels 3 (main) and 4 (storage) into the Sabertooth,
  positions scaled to read in microseconds, speed ramping off, the board's failsafe timer enabled on both
  (phidget_failsafe: reset every frame; a killed or hung driver leaves no pulse running).

The library module is a parameter (`phidget_library`) so that tests can run this backend against a
fake of the classes it uses. Phidget callbacks run on the library's threads: the sink must lock.
"""
from __future__ import annotations

import importlib
import math
import threading
import time
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable, Dict, List, Mapping, Optional

from kite_common.params import ParamSpec
from kite_model.rc_pulse import NEUTRAL_US
from kite_winch_driver.backends.base import Backend, BackendError, SensorSink
from kite_winch_driver.backends.phidget_failsafe import EEPHIDGET_FAILSAFE, EPHIDGET_FAILSAFE, ServoFailsafe

EPHIDGET_TIMEOUT = 3
EPHIDGET_NOTATTACHED = 52


def load_library(name: str = 'Phidget22') -> Any:
    """The phidget22 classes this backend uses, from the real library or a module offering the same names."""
    if name == 'Phidget22':
        from Phidget22.Devices.Encoder import Encoder
        from Phidget22.Devices.RCServo import RCServo
        from Phidget22.Devices.VoltageInput import VoltageInput
        from Phidget22.Devices.VoltageRatioInput import VoltageRatioInput
        from Phidget22.ErrorCode import ErrorCode
        from Phidget22.PhidgetException import PhidgetException
        from Phidget22.VoltageRatioSensorType import VoltageRatioSensorType
        from Phidget22.VoltageSensorType import VoltageSensorType
        return SimpleNamespace(Encoder=Encoder, RCServo=RCServo, VoltageInput=VoltageInput,
                               VoltageRatioInput=VoltageRatioInput, ErrorCode=ErrorCode,
                               PhidgetException=PhidgetException, VoltageRatioSensorType=VoltageRatioSensorType,
                               VoltageSensorType=VoltageSensorType)
    return importlib.import_module(name)


def describe(exc: Exception) -> str:
    code = getattr(exc, 'code', None)
    text = getattr(exc, 'description', '') or str(exc).splitlines()[0]
    return f'PhidgetException {code} ({text})' if code is not None else str(exc)


PARAMS = (
    ParamSpec('phidget_library', 'Phidget22', 'module with the phidget22 classes (tests: a fake)', read_only=True),
    ParamSpec('attach_timeout_ms', 5000, 'openWaitForAttachment timeout per channel, ms', 100, 60000),
    ParamSpec('encoder_serial', 54757, 'HighSpeed Encoder 1047 serial number (-1: any)', -1, 2**31 - 1),
    ParamSpec('encoder_channel', 0, 'encoder input on the 1047', 0, 3),
    ParamSpec('encoder_hub_port', -1, 'VINT hub port of the encoder (-1: not on a hub)', -1, 5),
    ParamSpec('encoder_data_interval_ms', 8, 'PositionChange event interval, ms (1047: >= 8)', 8, 1000),
    ParamSpec('ifkit_serial', 84416, 'InterfaceKit 8/8/8 serial number (-1: any)', -1, 2**31 - 1),
    ParamSpec('ifkit_hub_port', -1, 'VINT hub port of the analog inputs (-1: not on a hub)', -1, 5),
    ParamSpec('main_current_channel', 0, 'InterfaceKit analog input of the main 1122 current sensor', 0, 7),
    ParamSpec('storage_current_channel', 1, 'InterfaceKit analog input of the storage 1122 current sensor', 0, 7),
    ParamSpec('battery_voltage_channel', 2, 'InterfaceKit analog input of the 1135 battery voltage sensor', 0, 7),
    ParamSpec('analog_data_interval_ms', 8, 'analog input event interval, ms', 1, 1000),
    ParamSpec('servo_serial', 98473, 'AdvancedServo 1061 serial number (-1: any)', -1, 2**31 - 1),
    ParamSpec('servo_main_channel', 3, 'AdvancedServo output to the Sabertooth main drive', 0, 7),
    ParamSpec('servo_storage_channel', 4, 'AdvancedServo output to the Sabertooth storage drive', 0, 7),
)


@dataclass
class _Channel:
    key: str
    label: str
    ch: Any
    on_attach: Callable[[Any], None]


class PhidgetBackend(Backend):
    name = 'phidget'
    PARAMS = PARAMS

    def __init__(self, lib: Any = None):
        super().__init__()
        self._lib = lib
        self._channels: Dict[str, _Channel] = {}
        self._sink: Optional[SensorSink] = None
        self._settings: Mapping[str, Any] = {}
        self._lock = threading.Lock()
        self._engaged = False
        self._attach_errors: List[str] = []
        self.last_error = ''
        self._event_time_s = 0.0
        self.pulse_limits = {'servo_main': (1000.0, 2000.0), 'servo_storage': (1000.0, 2000.0)}
        self.failsafe: Optional[ServoFailsafe] = None
        self._failsafe_ready = False          # set once every channel is open: attach handlers then enable it
        self._reopening: set = set()
        self.devices: Dict[str, str] = {}     # key -> what the board says it is (name, SKU, serial, firmware)

    # ---- configure -----------------------------------------------------------------------
    def configure(self, settings: Mapping[str, Any], sink: SensorSink, node: Optional[Any] = None) -> None:
        self._settings, self._sink = settings, sink
        if 'main_limits' in settings:
            self.pulse_limits['servo_main'] = tuple(settings['main_limits'])
        if 'storage_limits' in settings:
            self.pulse_limits['servo_storage'] = tuple(settings['storage_limits'])
        if self._lib is None:
            try:
                self._lib = load_library(settings.get('phidget_library', 'Phidget22'))
            except Exception as exc:
                raise BackendError(f"cannot load the phidget22 library '{settings.get('phidget_library')}': {exc}; "
                                   'is the phidget22 wheel installed with libusb-1.0-0?') from exc
        lib, s = self._lib, settings
        self.failsafe = ServoFailsafe(lib.PhidgetException, describe)
        plan = channel_plan(lib, s, self)
        self._analog = {'main_current': math.nan, 'storage_current': math.nan, 'battery': math.nan}
        self._seen = set()
        try:
            for key, label, cls, serial, channel, hub_port, setup in plan:
                self._open(key, label, cls, serial, channel, hub_port, setup, s['attach_timeout_ms'])
        except BackendError:
            self.close()
            raise
        # after every channel is open: the timers must not run out while a later board attaches
        self._failsafe_ready = True
        for entry in self._servos():
            self._enable_failsafe(entry)
        # the 1047 counts from 0 when its channel opens: the cable reference has a count before the first event
        sink.on_encoder(0, 0, 0.0, 0.0)

    def _open(self, key, label, cls, serial, channel, hub_port, setup, timeout_ms) -> None:
        lib = self._lib
        try:
            ch = cls()
            if serial >= 0:
                ch.setDeviceSerialNumber(serial)
            if hub_port >= 0:
                ch.setHubPort(hub_port)
            ch.setChannel(channel)
        except lib.PhidgetException as exc:
            raise BackendError(f'{label}: cannot create the channel: {describe(exc)}') from exc
        entry = _Channel(key, label, ch, setup)
        ch.setOnAttachHandler(lambda c, e=entry: self._attached(e))
        ch.setOnDetachHandler(lambda c, e=entry: self._detached(e))
        ch.setOnErrorHandler(lambda c, code, text, e=entry: self._error(e, code, text))
        if key == 'encoder':
            ch.setOnPositionChangeHandler(self._on_position_change)
        elif key in ('main_current', 'storage_current'):
            ch.setOnSensorChangeHandler(lambda c, value, unit, k=key: self._on_analog(k, c))
        elif key == 'battery':
            ch.setOnSensorChangeHandler(lambda c, value, unit: self._on_analog('battery', c))
        self._channels[key] = entry
        self._attach_errors = []
        try:
            ch.openWaitForAttachment(timeout_ms)
        except lib.PhidgetException as exc:
            if exc.code == EPHIDGET_TIMEOUT:
                raise BackendError(f'{label} did not attach within {timeout_ms} ms ({describe(exc)}): is it '
                                   'plugged in, the serial number right, libusb-1.0 installed and the udev rule '
                                   'giving this user access?') from exc
            raise BackendError(f'{label}: open failed: {describe(exc)}') from exc
        if self._attach_errors:
            raise BackendError(f'{label}: attached but could not be set up: {"; ".join(self._attach_errors)}')

    # ---- attach / detach (library threads) -----------------------------------------------
    def _attached(self, entry: _Channel) -> None:
        try:
            entry.on_attach(entry)
        except self._lib.PhidgetException as exc:
            self._attach_errors.append(describe(exc))
            if self._sink:
                self._sink.on_device(entry.label, False, f'{entry.label}: set-up after attach failed: {describe(exc)}')
            return
        self.devices[entry.key] = _device_info(entry)
        if self._sink:
            self._sink.on_device(entry.label, True)

    def _detached(self, entry: _Channel) -> None:
        if self._sink:
            self._sink.on_device(entry.label, False, f'{entry.label} detached')

    def _error(self, entry: _Channel, code: int, text: str) -> None:
        # kept for diagnostics only: the raw reading still arrives (a saturated 1122 reads its rail)
        self.last_error = f'{entry.label}: error event {code} ({text})'
        if code == EEPHIDGET_FAILSAFE:
            self._failsafe_fired(entry, f'error event {code} ({text})')

    def _enable_failsafe(self, entry: _Channel) -> None:
        self.failsafe.enable(entry.key, entry.label, entry.ch, float(self._settings.get('hardware_failsafe_s', 0.15)))

    def _failsafe_fired(self, entry: _Channel, how: str) -> None:
        """The board's failsafe ran out (frames stopped): it disengaged; the channel is reopened to recover."""
        self.failsafe.fired(entry.key)
        if self._sink:
            self._sink.on_device(entry.label, False, f'{entry.label}: hardware failsafe fired ({how}): the board '
                                                     'disengaged the output; reopening the channel')
        if entry.key not in self._reopening:
            self._reopening.add(entry.key)
            threading.Thread(target=reopen, args=(self, entry), name=f'reopen-{entry.key}', daemon=True).start()

    def _setup_encoder(self, entry: _Channel) -> None:
        entry.ch.setDataInterval(int(self._settings['encoder_data_interval_ms']))

    def _setup_current(self, entry: _Channel) -> None:
        entry.ch.setDataInterval(int(self._settings['analog_data_interval_ms']))
        entry.ch.setSensorType(self._lib.VoltageRatioSensorType.SENSOR_TYPE_1122_DC)

    def _setup_battery(self, entry: _Channel) -> None:
        entry.ch.setDataInterval(int(self._settings['analog_data_interval_ms']))
        entry.ch.setSensorType(self._lib.VoltageSensorType.SENSOR_TYPE_1135)

    def _setup_servo(self, entry: _Channel) -> None:
        lo, hi = self.pulse_limits[entry.key]
        ch = entry.ch
        # positions in microseconds: the position range equals the pulse-width range
        ch.setMaxPulseWidth(hi)
        ch.setMinPulseWidth(lo)
        ch.setMaxPosition(hi)
        ch.setMinPosition(lo)
        ch.setSpeedRampingState(False)      # the driver's own slew limit shapes the pulses
        ch.setTargetPosition(NEUTRAL_US)
        if self._failsafe_ready:            # a re-plugged or reopened board: its failsafe again, before engaging
            self._enable_failsafe(entry)
        if self._engaged:
            ch.setEngaged(True)

    # ---- sensor events (library threads) -------------------------------------------------
    def _on_position_change(self, ch: Any, position_change: int, time_change_ms: float, index_triggered) -> None:
        with self._lock:
            self.snapshot.position += int(position_change)
            self._event_time_s += time_change_ms / 1000.0
            self.snapshot.event_time_s = self._event_time_s
            position, event_time = self.snapshot.position, self._event_time_s
        self._sink.on_encoder(position, int(position_change), float(time_change_ms), event_time)

    def _on_analog(self, key: str, ch: Any) -> None:
        try:
            raw = ch.getVoltageRatio() if key != 'battery' else ch.getVoltage()
        except self._lib.PhidgetException:
            raw = math.nan            # e.g. saturated: the range check trips on NaN
        with self._lock:
            self._analog[key] = raw
            self._seen.add(key)
            main, storage, battery = (self._analog['main_current'], self._analog['storage_current'],
                                      self._analog['battery'])
            self.snapshot.main_ratio, self.snapshot.storage_ratio, self.snapshot.battery_sensor_v = (
                main, storage, battery)
            ready = key == 'main_current' and len(self._seen) == 3
        # one reading of the three per main-current event, once every input has reported once
        if ready:
            self._sink.on_analog(main, storage, battery)

    # ---- outputs -------------------------------------------------------------------------
    def _servos(self):
        return [self._channels[k] for k in ('servo_main', 'servo_storage') if k in self._channels]

    def activate(self) -> None:
        missing = self.failsafe.missing() if self.failsafe is not None else 'not configured'
        if missing and self._settings.get('require_hardware_failsafe', False):
            raise BackendError(f'hardware failsafe not available: {missing}; require_hardware_failsafe is true '
                               '(the field profile): the outputs stay disengaged. Update the 1061 firmware, or set '
                               'require_hardware_failsafe false only with a hardware e-stop in the battery line')
        self._engaged = True
        for entry in self._servos():
            try:
                entry.ch.setTargetPosition(NEUTRAL_US)
                entry.ch.setEngaged(True)
            except self._lib.PhidgetException as exc:
                self._engaged = False
                self.go_safe()
                raise BackendError(f'{entry.label}: cannot engage at neutral: {describe(exc)}') from exc

    def write(self, main_pulse_us: float, storage_pulse_us: float) -> None:
        for key, pulse in (('servo_main', main_pulse_us), ('servo_storage', storage_pulse_us)):
            entry = self._channels.get(key)
            if entry is None:
                continue
            try:
                entry.ch.setTargetPosition(float(pulse))
                self.failsafe.reset(key, entry.ch)
            except self._lib.PhidgetException as exc:
                if exc.code == EPHIDGET_FAILSAFE:
                    self._failsafe_fired(entry, describe(exc))
                    continue
                cause = (f'{entry.label} not attached ({describe(exc)})' if exc.code == EPHIDGET_NOTATTACHED
                         else f'{entry.label}: setTargetPosition({pulse:.0f}) failed: {describe(exc)}')
                self._sink.on_device(entry.label, False, cause)

    def go_safe(self) -> None:
        for entry in self._servos():
            try:
                entry.ch.setTargetPosition(NEUTRAL_US)
            except Exception:  # a lost device cannot be driven; the Sabertooth's R/C timeout stops it
                pass

    def deactivate(self) -> None:
        self.go_safe()

    def report(self) -> Dict[str, str]:
        """For /diagnostics and kite preflight: each board as it names itself, and the hardware failsafe."""
        out = {f'device.{k}': v for k, v in sorted(self.devices.items())}
        out['hardware_failsafe'] = self.failsafe.status() if self.failsafe is not None else 'OFF: not configured'
        for k, note in sorted(self.failsafe.notes.items() if self.failsafe is not None else ()):
            out[f'hardware_failsafe.{k}'] = note
        return out

    def close(self) -> None:
        self.go_safe()
        self._failsafe_ready = False
        self._engaged = False
        for entry in list(self._channels.values()):
            try:
                if entry.key.startswith('servo'):
                    entry.ch.setEngaged(False)
            except Exception:
                pass
            try:
                entry.ch.close()
            except Exception:
                pass
        self._channels.clear()


def _device_info(entry: _Channel) -> str:
    """'<name> (<SKU>) serial <n> firmware <version>, <label>' as the attached board reports it."""
    ch = entry.ch
    try:
        return (f'{ch.getDeviceName()} ({ch.getDeviceSKU()}) serial {ch.getDeviceSerialNumber()} firmware '
                f'{ch.getDeviceVersion()}: {entry.label}')
    except Exception as exc:  # an old library or board without the call: say so, the channel still works
        return f'attached ({describe(exc)} asking for its name): {entry.label}'


# key, label (the serial and channel filled in), class, serial, channel and hub-port parameters, set-up
_PLAN = (
    ('encoder', 'encoder (HighSpeed Encoder 1047 serial {} channel {})', 'Encoder', 'encoder_serial', 'encoder_channel',
     'encoder_hub_port', '_setup_encoder'),
    ('main_current', 'main current sensor (1122 on InterfaceKit {} input {})', 'VoltageRatioInput', 'ifkit_serial',
     'main_current_channel', 'ifkit_hub_port', '_setup_current'),
    ('storage_current', 'storage current sensor (1122 on InterfaceKit {} input {})', 'VoltageRatioInput',
     'ifkit_serial', 'storage_current_channel', 'ifkit_hub_port', '_setup_current'),
    ('battery', 'battery voltage sensor (1135 on InterfaceKit {} input {})', 'VoltageInput', 'ifkit_serial',
     'battery_voltage_channel', 'ifkit_hub_port', '_setup_battery'),
    ('servo_main', 'main drive servo output (AdvancedServo 1061 serial {} channel {})', 'RCServo', 'servo_serial',
     'servo_main_channel', None, '_setup_servo'),
    ('servo_storage', 'storage drive servo output (AdvancedServo 1061 serial {} channel {})', 'RCServo',
     'servo_serial', 'servo_storage_channel', None, '_setup_servo'),
)


def channel_plan(lib: Any, s: Mapping[str, Any], b: 'PhidgetBackend') -> List[tuple]:
    """(key, label, class, serial, channel, hub port, set-up) of each channel, in the order they are opened."""
    return [(key, label.format(s[serial], s[channel]), getattr(lib, cls), s[serial], s[channel],
             s[hub] if hub else -1, getattr(b, setup)) for key, label, cls, serial, channel, hub, setup in _PLAN]


def reopen(b: 'PhidgetBackend', entry: _Channel) -> None:
    """Close and reopen a channel whose failsafe fired (the one way out of that state); its attach handler sets
    it up again, failsafe included."""
    try:
        try:
            entry.ch.close()
        except b._lib.PhidgetException:
            pass
        time.sleep(0.05)
        entry.ch.openWaitForAttachment(int(b._settings['attach_timeout_ms']))
    except b._lib.PhidgetException as exc:
        if b._sink:
            b._sink.on_device(entry.label, False, f'{entry.label}: reopen after the failsafe failed: {describe(exc)}')
    finally:
        b._reopening.discard(entry.key)
