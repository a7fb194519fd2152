"""The safety's limits: each field is a driver parameter of the same name (kite_common.params.setting).

The driver node declares them with specs_from_dataclass and builds them with dataclass_from_values; the
`winch` field is the shared `winch.*` block (kite_model.winch_settings), as the controller declares it; the
`calibration`, `polarity` and `jog` groups are the field day's (`calibration.main_current_zero_a`, ...).
docs/driver.md has the same table. Plain Python.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

from kite_common.params import setting
from kite_model.winch import THESIS_WINCH
from kite_model.winch_settings import WinchSettings
from kite_winch_driver.conversions import MAIN_LIMITS, STORAGE_LIMITS, ChannelLimits

_STORAGE = THESIS_WINCH.storage


@dataclass(frozen=True)
class CalibrationSettings:
    """Each analog input's zero and gain (kite calibrate): value = gain * (datasheet reading - zero)."""
    main_current_zero_a: float = setting(
        0.0, 'main 1122: its datasheet reading at zero current (kite calibrate, drive neutral)', -10.0, 10.0)
    main_current_gain: float = setting(
        1.0, 'main 1122: clamp-meter current / (datasheet reading - zero) (kite calibrate)', 0.8, 1.25)
    storage_current_zero_a: float = setting(
        0.0, 'storage 1122: its datasheet reading at zero current (kite calibrate)', -10.0, 10.0)
    storage_current_gain: float = setting(
        1.0, 'storage 1122: clamp-meter current / (datasheet reading - zero) (kite calibrate)', 0.8, 1.25)
    battery_voltage_zero_v: float = setting(
        0.0, '1135: its datasheet reading at 0 V (a second meter point; kite calibrate keeps 0)', -2.0, 2.0)
    battery_voltage_gain: float = setting(
        1.0, '1135: meter volts / (datasheet reading - zero) (kite calibrate)', 0.8, 1.25)


@dataclass(frozen=True)
class PolaritySettings:
    """How the prototype is wired, against the sign convention (+ pay-out); kite preflight checks them."""
    encoder_reversed: bool = setting(False, 'the encoder counts down while the cable pays out: counts negated')
    main_current_reversed: bool = setting(False, 'the main 1122 is mounted the other way: its current negated')
    storage_current_reversed: bool = setting(False, 'the storage 1122 is mounted the other way: its current negated')
    main_servo_reversed: bool = setting(
        False, 'the main drive turns the reel-in way for a pay-out pulse: pulses mirrored about 1500 us')
    storage_servo_reversed: bool = setting(
        False, 'the storage drive turns the other way: pulses mirrored about 1500 us')


@dataclass(frozen=True)
class JogSettings:
    """The driver's own short drives (kite preflight's polarity jog, kite calibrate's holds)."""
    max_voltage_v: float = setting(3.0, 'largest |voltage| of a jog or calibration hold', 0.5, 6.0)
    # a gain from a 1.4 A hold: the mean of 10 s of 0.25 A-rms readings is within 0.5 % (1 sigma)
    max_duration_s: float = setting(10.0, 'longest jog or calibration hold', 0.1, 30.0)
    # 5 rad/s of the motor is 3 cm/s of cable (k = 163 rad/m)
    still_speed_radps: float = setting(5.0, 'main motor slower than this counts as still (a jog and a length set '
                                       'need it)', 0.5, 100.0)
    polarity_min_counts: int = setting(40, 'a polarity check needs the encoder to move at least this many counts',
                                       1, 100000)
    polarity_min_current_a: float = setting(0.3, 'a polarity check needs the mean current to move at least this '
                                            'far from its neutral value', 0.05, 10.0)


@dataclass(frozen=True)
class SafetySettings:
    # diff_drive_controller uses 0.5 s; ours is tighter, the last line of safety
    watchdog_timeout_s: float = setting(0.1, 'command older than this: neutral, latched until arm', 0.02, 0.5)
    servo_frame_s: float = setting(0.02, 'R/C servo frame period (50 Hz)', 0.005, 0.1, read_only=True)
    main_peak_current_a: float = setting(29.0, 'main drive peak current trip', 1.0, 50.0)   # DESIGN.md 4
    # one to three readings are a switching spike; a stall or cable break stays (docs/driver.md, Parameters)
    main_peak_readings: int = setting(
        4, 'consecutive main current readings above the peak that trip (125 Hz: 4 = 24-32 ms)', 1, 25)
    # between the controller's 26 A set-point and the trip: commands reach the driver late, its readings do not
    main_clamp_current_a: float = setting(
        27.0, 'each frame the main voltage is clamped to the window around the newest reading\'s back emf '
        '(V - R*i) that keeps the main current under this', 1.0, 50.0)
    main_continuous_current_a: float = setting(12.5, 'main drive continuous current (I^2t reference)', 1.0, 29.0)
    # I^2t as a first-order heating model: the time constant is assumed, not in the thesis
    main_thermal_time_constant_s: float = setting(
        900.0, 'I^2t: time constant of the heating model (RMS current over about this long vs the continuous '
        'rating)', 1.0, 7200.0)
    # 1.5 x the 12 V storage motor's free speed (11,800 rpm)
    storage_speed_limit_radps: float = setting(1850.0, 'storage motor over-speed trip', 10.0, 5000.0)
    storage_speed_hold_s: float = setting(0.1, 'time above the speed limit before the trip', 0.0, 5.0)
    storage_unloaded_current_a: float = setting(
        0.5, 'storage drive driven but drawing less than this: belt slip / runaway trip (0: off)', 0.0, 5.0)
    storage_unloaded_voltage_v: float = setting(
        3.0, 'storage voltage above which the unloaded check applies', 0.5, 24.0)
    storage_unloaded_hold_s: float = setting(0.5, 'time unloaded before the trip', 0.05, 10.0)
    storage_resistance_ohm: float = setting(
        _STORAGE.resistance_ohm, 'storage motor resistance (speed estimate)', 0.01, 10.0)
    storage_k_e_vs_per_rad: float = setting(_STORAGE.k_e_vs_per_rad, 'storage motor back-emf constant', 1e-4, 1.0)
    # pulses reach the Sabertooth late: a reading may show the current of an older voltage
    storage_speed_lag_s: float = setting(
        0.3, 'speed estimate: a reading may reflect any storage voltage applied this long before it', 0.0, 2.0)
    # 24 V lead acid: the ~20 % sag at launch (Figure 10.32) must not trip
    battery_min_v: float = setting(18.0, 'battery under-voltage trip', 0.0, 30.0)
    battery_hold_s: float = setting(2.0, 'time below the minimum before the trip', 0.0, 60.0)
    battery_rearm_margin_v: float = setting(1.0, 'rearm needs battery_min_v + this', 0.0, 10.0)
    encoder_stale_s: float = setting(0.25, 'no encoder event this long while current flows: trip', 0.02, 10.0)
    encoder_stale_current_a: float = setting(3.0, 'current above which the encoder must move', 0.0, 29.0)
    sensor_timeout_s: float = setting(0.5, 'no analog reading this long: device detached', 0.02, 10.0)
    sensor_stuck_s: float = setting(
        0.5, 'a current reading unchanged this long while its drive changes: sensor stuck', 0.1, 10.0)
    # 2 V and 40 rad/s each move a working main current reading by about 11 A
    sensor_stuck_voltage_v: float = setting(
        2.0, 'applied voltage change that must move a working current reading', 0.5, 48.0)
    sensor_stuck_speed_radps: float = setting(
        40.0, 'main motor speed change that must move a working main current reading', 1.0, 2000.0)
    # the rails (+-37.9 A) are valid readings of a saturated sensor and count as that current
    current_ratio_min: float = setting(0.0, '1122 valid voltage ratio, low end', 0.0, 0.5)
    current_ratio_max: float = setting(1.0, '1122 valid voltage ratio, high end', 0.5, 1.0)
    battery_sensor_min_v: float = setting(0.05, '1135 valid sensor volts, low end', 0.0, 2.5)
    battery_sensor_max_v: float = setting(4.95, '1135 valid sensor volts, high end', 2.5, 5.0)
    # normal operation only: a trip goes neutral at once
    pulse_slew_us_per_s: float = setting(2500.0, 'pulse slew limit in normal operation', 10.0, 100000.0)
    main_pulse_min_us: float = setting(
        MAIN_LIMITS.min_us, 'main drive pulse limit, low (full reverse)', 1000.0, 1499.0)
    main_pulse_max_us: float = setting(
        MAIN_LIMITS.max_us, 'main drive pulse limit, high (full forward)', 1501.0, 2000.0)
    storage_pulse_min_us: float = setting(
        STORAGE_LIMITS.min_us, 'storage drive pulse limit, low (-12 V of 24 V)', 1000.0, 1499.0)
    storage_pulse_max_us: float = setting(
        STORAGE_LIMITS.max_us, 'storage drive pulse limit, high (+12 V of 24 V)', 1501.0, 2000.0)
    storage_overdrive_min_us: float = setting(
        STORAGE_LIMITS.overdrive_min_us, 'storage launch overdrive limit, low', 1000.0, 1499.0)
    storage_overdrive_max_us: float = setting(
        STORAGE_LIMITS.overdrive_max_us, 'storage launch overdrive limit, high', 1501.0, 2000.0)
    # the launch of Figure 10.3 needs 1 s
    storage_overdrive_max_s: float = setting(1.5, 'longest storage overdrive window', 0.0, 5.0)
    storage_overdrive_cooldown_s: float = setting(5.0, 'time before another overdrive window', 0.0, 600.0)
    # frames stop when the executor stalls or a Phidget call hangs: a thread of its own writes neutral
    frame_watchdog_s: float = setting(
        0.1, 'no servo frame written for this long: neutral from the frame watchdog thread', 0.04, 0.5)
    # the 1061 disengages (no pulses) when its failsafe timer runs out; the Sabertooth's R/C timeout then stops
    hardware_failsafe_s: float = setting(
        0.15, 'RCServo failsafe time (phidget backend; reset every frame; raised to the device minimum)', 0.05, 5.0)
    require_hardware_failsafe: bool = setting(
        False, 'phidget backend: refuse to activate if the servo board refuses RCServo.enableFailsafe')
    calibration: CalibrationSettings = field(default_factory=CalibrationSettings)
    polarity: PolaritySettings = field(default_factory=PolaritySettings)
    jog: JogSettings = field(default_factory=JogSettings)
    winch: WinchSettings = field(default_factory=WinchSettings)

    def __post_init__(self):
        _ = self.main_limits, self.storage_limits     # bad pulse limits are refused here, not at the first frame

    @cached_property
    def main_limits(self) -> ChannelLimits:
        return ChannelLimits(self.main_pulse_min_us, self.main_pulse_max_us)

    @cached_property
    def storage_limits(self) -> ChannelLimits:
        return ChannelLimits(self.storage_pulse_min_us, self.storage_pulse_max_us,
                             self.storage_overdrive_min_us, self.storage_overdrive_max_us)
