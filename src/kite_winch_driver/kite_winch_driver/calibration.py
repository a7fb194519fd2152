"""The analog readings in SI with the day's calibration and the prototype's polarity (plain Python).

value = sign * gain * (datasheet reading - zero): the 1122 and 1135 lines of kite_model.phidgets (their
datasheets; the thesis 8.8 found the readings noisy and took the constants as printed) corrected by a zero
and a gain measured on the day (`kite calibrate`), then negated where a sensor is mounted the other way.
The encoder's polarity and the cable-length reference are cable_reference's; the pulses' mirror is here.
"""
from __future__ import annotations

from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_model.rc_pulse import NEUTRAL_US
from kite_winch_driver.safety_settings import SafetySettings


def main_current_a(s: SafetySettings, ratio: float) -> float:
    """Main drive current, A, + pay-out, from the main 1122's voltage ratio."""
    c = s.calibration
    i = c.main_current_gain * (current_from_1122_ratio(ratio) - c.main_current_zero_a)
    return -i if s.polarity.main_current_reversed else i


def storage_current_a(s: SafetySettings, ratio: float) -> float:
    """Storage drive current, A, + pay-out direction of the drum, from the storage 1122's voltage ratio."""
    c = s.calibration
    i = c.storage_current_gain * (current_from_1122_ratio(ratio) - c.storage_current_zero_a)
    return -i if s.polarity.storage_current_reversed else i


def battery_voltage_v(s: SafetySettings, sensor_v: float) -> float:
    """Battery terminal voltage, V, from the 1135's sensor volts."""
    c = s.calibration
    return c.battery_voltage_gain * (voltage_from_1135(sensor_v) - c.battery_voltage_zero_v)


def mirrored(pulse_us: float, reversed_: bool) -> float:
    """The pulse on the wire: mirrored about neutral (1500 us) for a drive that turns the other way."""
    return 2.0 * NEUTRAL_US - pulse_us if reversed_ else pulse_us


def wire_pulses(s: SafetySettings, main_us: float, storage_us: float):
    """The two pulses as written to the servo channels (polarity.*_servo_reversed applied)."""
    p = s.polarity
    return mirrored(main_us, p.main_servo_reversed), mirrored(storage_us, p.storage_servo_reversed)
