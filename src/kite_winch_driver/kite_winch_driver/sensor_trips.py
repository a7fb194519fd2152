"""The sensor trips: a reading outside its valid range, a current sensor stuck while its drive moves, and a
device that went away (plain Python). Each latches its bit with a cause and says what keeps it from rearming.
"""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple

from kite_model.contract import FAULT_DEVICE_DETACHED as DEVICE_DETACHED
from kite_model.contract import FAULT_SENSOR_RANGE as SENSOR_RANGE
from kite_winch_driver.safety_settings import SafetySettings
from kite_winch_driver.safety_state import Latches
from kite_winch_driver.stuck_sensor import StuckSensor


class SensorRange:
    """Readings that cannot be (outside the sensor's valid range, or NaN): not used, and a trip."""

    def __init__(self, latches: Latches):
        self.latches = latches
        self.bad: Dict[str, str] = {}

    def check(self, s: SafetySettings, main_ratio: float, storage_ratio: float,
              battery_sensor_v: float) -> Tuple[bool, bool, bool]:
        """Whether each of the three readings is valid."""
        return (self._valid('main current sensor (1122) voltage ratio', main_ratio,
                            s.current_ratio_min, s.current_ratio_max),
                self._valid('storage current sensor (1122) voltage ratio', storage_ratio,
                            s.current_ratio_min, s.current_ratio_max),
                self._valid('battery sensor (1135) volts', battery_sensor_v,
                            s.battery_sensor_min_v, s.battery_sensor_max_v))

    def _valid(self, what: str, value: float, lo: float, hi: float) -> bool:
        if math.isfinite(value) and lo <= value <= hi:
            self.bad.pop(what, None)
            return True
        cause = f'{what} = {value!r} outside its valid range [{lo:g}, {hi:g}]'
        self.bad[what] = cause
        self.latches.trip(SENSOR_RANGE, cause)
        return False

    def present(self) -> List[str]:
        return list(self.bad.values())


class StuckCurrentSensors:
    """The two 1122s, each watched for a bit-identical ratio while its applied voltage (main: or speed) moves."""

    def __init__(self, latches: Latches, s: SafetySettings):
        self.latches = latches
        rails = (s.current_ratio_min, s.current_ratio_max)
        self.detectors = {'main': StuckSensor(s.sensor_stuck_s, {'voltage': s.sensor_stuck_voltage_v,
                                                                 'speed': s.sensor_stuck_speed_radps}, rails),
                          'storage': StuckSensor(s.sensor_stuck_s, {'voltage': s.sensor_stuck_voltage_v}, rails)}

    def update_settings(self, s: SafetySettings) -> None:
        for d in self.detectors.values():
            d.hold_s, d.rails = s.sensor_stuck_s, (s.current_ratio_min, s.current_ratio_max)
            d.thresholds = {k: v for k, v in (('voltage', s.sensor_stuck_voltage_v),
                                              ('speed', s.sensor_stuck_speed_radps)) if k in d.thresholds}

    def check(self, t: float, which: str, ratio: float, current_a: float, markers: Dict[str, float]) -> None:
        verdict = self.detectors[which].update(t, ratio, markers)
        if verdict is None:
            return
        moved = ' and '.join(f'the applied {which} voltage changed by {x:.1f} V' if k == 'voltage'
                             else f'the motor speed changed by {x:.0f} rad/s' for k, x in verdict.changes.items())
        self.latches.trip(SENSOR_RANGE, f'{which} current sensor stuck at {current_a:.2f} A for '
                                        f'{verdict.duration_s:.2f} s (1122 ratio {ratio!r} identical over '
                                        f'{verdict.readings} readings) while {moved}')

    def present(self) -> List[str]:
        return [f'{which} current sensor still stuck at ratio {d.stuck_value!r}'
                for which, d in self.detectors.items() if d.stuck_value is not None]


class DeviceWatch:
    """Devices that went away: a detach, a failed write, or no analog reading within sensor_timeout_s."""

    def __init__(self, latches: Latches):
        self.latches = latches
        self.detached: Dict[str, str] = {}

    def on_device(self, device: str, attached: bool, cause: str = '') -> None:
        if attached:
            self.detached.pop(device, None)
        else:
            why = cause or f'{device} detached'
            self.detached[device] = why
            self.latches.trip(DEVICE_DETACHED, why)

    def check_timeout(self, s: SafetySettings, t: float, analog_time: Optional[float]) -> None:
        # before the first reading the outputs are held (not latched): the seam or devices may start later
        if analog_time is not None and t - analog_time > s.sensor_timeout_s:
            self.on_device('analog', False, f'no analog sensor reading for {t - analog_time:.2f} s '
                                            f'(timeout {s.sensor_timeout_s:g} s)')

    def present(self) -> List[str]:
        return list(self.detached.values())

    def present_timeout(self, s: SafetySettings, t: float, analog_time: Optional[float]) -> List[str]:
        if analog_time is not None and t - analog_time > s.sensor_timeout_s:
            return [f'no analog reading for {t - analog_time:.2f} s']
        return []
