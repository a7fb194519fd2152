"""The driver's last line of safety: a pure state machine fed time, commands and sensor readings.

It returns the two servo pulses (neutral 1500 us on any fault) and the fault bits of
kite_interfaces/WinchSensors with a cause for each. Plain Python: the node calls it, the tests
drive it with their own clock. Times are seconds on one monotonic clock.

Latches and how they clear:
- COMMAND_STALE and NOT_ARMED: a fresh WinchCommand with arm=true (the controller re-arms).
- everything else (ESTOP and the hardware trips): rearm() (EStop service, rearm=true), only when
  the cause is gone; the driver is then NOT_ARMED until the controller re-arms.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Deque, Dict, List, Optional, Tuple

from kite_model.contract import FAULT_COMMAND_STALE as COMMAND_STALE
from kite_model.contract import FAULT_DEVICE_DETACHED as DEVICE_DETACHED
from kite_model.contract import FAULT_ENCODER_STALE as ENCODER_STALE
from kite_model.contract import FAULT_ESTOP as ESTOP
from kite_model.contract import FAULT_MAIN_OVERCURRENT as MAIN_OVERCURRENT
from kite_model.contract import FAULT_NAMES, flag_names
from kite_model.contract import FAULT_NOT_ARMED as NOT_ARMED
from kite_model.contract import FAULT_SENSOR_RANGE as SENSOR_RANGE
from kite_model.contract import FAULT_STORAGE_OVERSPEED as STORAGE_OVERSPEED
from kite_model.contract import FAULT_UNDERVOLTAGE as UNDERVOLTAGE
from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_model.rc_pulse import NEUTRAL_US, voltage_from_pulse
from kite_winch_driver.conversions import (
    MAIN_LIMITS,
    STORAGE_LIMITS,
    ChannelLimits,
    OverdriveWindow,
    limited_pulse,
    slew,
)
from kite_winch_driver.stuck_sensor import StuckSensor

_CONTROLLER_LATCHES = COMMAND_STALE | NOT_ARMED


def fault_names(bits: int) -> List[str]:
    return flag_names(bits, FAULT_NAMES)


@dataclass(frozen=True)
class SafetySettings:
    watchdog_s: float = 0.1                 # command older than this: neutral (diff_drive uses 0.5 s)
    frame_s: float = 0.02                   # R/C servo frame (50 Hz)
    main_peak_a: float = 29.0               # main motor peak current (DESIGN.md 4)
    main_peak_readings: int = 4             # consecutive readings above the peak trip: at 125 Hz 24-32 ms. One
    #                                         or two readings are a spike (PWM switching, 0.25 A rms noise makes a
    #                                         27 A current read 29 A once in ~1e15); a stall or cable break stays
    main_cont_a: float = 12.5               # main motor continuous current
    main_thermal_time_constant_s: float = 900.0  # I^2t as a first-order heating model (assumed, not in the thesis)
    storage_speed_limit_radps: float = 1850.0  # 1.5 x the 12 V motor's free speed (11,800 rpm)
    storage_speed_hold_s: float = 0.1
    storage_unloaded_current_a: float = 0.5  # |filtered current| below this while driven: belt slipped,
    storage_unloaded_voltage_v: float = 3.0  # the motor runs away unloaded (0 A disables the check)
    storage_unloaded_hold_s: float = 0.5
    storage_current_filter_s: float = 0.2   # low-pass of the storage current for that check (noise 0.25 A)
    storage_resistance_ohm: float = 0.4615  # for the back-emf speed estimate
    storage_k_e_vs_per_rad: float = 0.0094
    storage_speed_lag_s: float = 0.3        # a reading may reflect a voltage applied up to this long before it
    #                                         (pulse delivery to the Sabertooth): the estimate takes the least
    #                                         speed any voltage of that span gives (under load: 0.85 V/rad/s lag
    #                                         errors made 2068 rad/s from a 1200 rad/s motor, docs/reliability.md)
    battery_min_v: float = 18.0             # 24 V lead acid: ~20 % sag at launch is allowed (Fig 10.32)
    battery_hold_s: float = 2.0
    battery_rearm_margin_v: float = 1.0
    encoder_stale_s: float = 0.25           # no encoder event this long ...
    encoder_stale_current_a: float = 3.0    # ... while |main current| is above this
    sensor_timeout_s: float = 0.5           # no analog reading this long: the device went away
    sensor_stuck_s: float = 0.5             # a current reading bit-identical this long ...
    sensor_stuck_voltage_v: float = 2.0     # ... while the applied voltage moved this much (main: 11 A), ...
    sensor_stuck_speed_radps: float = 40.0  # ... or the main motor speed this much (11 A): a dead sensor
    counts_per_rev: int = 4096              # encoder counts per main motor revolution (motor speed)
    current_ratio_min: float = 0.0          # 1122 valid voltage ratio; the rails (+-37.9 A) are valid readings
    current_ratio_max: float = 1.0          # of a saturated sensor and count as that current
    battery_sensor_min_v: float = 0.05      # 1135 valid sensor volts
    battery_sensor_max_v: float = 4.95
    slew_us_per_s: float = 2500.0           # pulse slew limit in normal operation (not on a trip)
    main_limits: ChannelLimits = MAIN_LIMITS
    storage_limits: ChannelLimits = STORAGE_LIMITS
    overdrive_max_s: float = 1.5            # launch overdrive of the storage drive (Figure 10.3: 1 s)
    overdrive_cooldown_s: float = 5.0


@dataclass
class Readings:
    """Latest sensor values in SI (and raw), as the driver publishes them."""
    main_ratio: float = float('nan')
    storage_ratio: float = float('nan')
    battery_sensor_v: float = float('nan')
    main_current_a: float = 0.0
    storage_current_a: float = 0.0
    battery_v: float = float('nan')
    analog_time: Optional[float] = None
    encoder_position: int = 0
    encoder_event_time_s: float = 0.0
    encoder_events: int = 0
    encoder_time: Optional[float] = None
    motor_speed_radps: float = 0.0          # main motor, from successive encoder events (device time)
    storage_speed_radps: float = 0.0
    storage_current_filtered_a: float = 0.0
    heat_a2: float = 0.0                    # I^2t state: low-passed i^2, A^2 (steady state: the RMS current^2)


@dataclass
class Outputs:
    main_pulse_us: float = NEUTRAL_US
    storage_pulse_us: float = NEUTRAL_US
    main_applied_v: float = 0.0
    storage_applied_v: float = 0.0
    main_saturated: bool = False
    storage_saturated: bool = False
    engaged: bool = False
    faults: int = 0
    cause: str = ''


@dataclass
class _Command:
    t: float
    main_v: float
    storage_v: float
    sequence: int


@dataclass
class Safety:
    settings: SafetySettings = field(default_factory=SafetySettings)

    def __post_init__(self):
        self.readings = Readings()
        self.active = False
        self.armed = False
        self._latched = 0
        self._causes: Dict[int, str] = {}
        self._new: List[Tuple[int, str]] = []
        self._log: List[str] = []
        self._cmd: Optional[_Command] = None
        self._out = Outputs()
        self._t_frame: Optional[float] = None
        self._t_encoder_from = 0.0
        self._over_peak_since: Optional[float] = None
        self._over_peak_n = 0
        self._storage_v_hist: Deque[Tuple[float, float]] = deque()   # (frame time, applied storage voltage)
        self._stuck = self._stuck_detectors()
        self._overspeed_since: Optional[float] = None
        self._unloaded_since: Optional[float] = None
        self._low_battery_since: Optional[float] = None
        self._bad_sensors: Dict[str, str] = {}
        self._detached: Dict[str, str] = {}
        self.sequence_gaps = 0
        self.window = OverdriveWindow(self.settings.overdrive_max_s, self.settings.overdrive_cooldown_s)

    def _stuck_detectors(self) -> Dict[str, StuckSensor]:
        s = self.settings
        rails = (s.current_ratio_min, s.current_ratio_max)
        return {'main': StuckSensor(s.sensor_stuck_s, {'voltage': s.sensor_stuck_voltage_v,
                                                       'speed': s.sensor_stuck_speed_radps}, rails),
                'storage': StuckSensor(s.sensor_stuck_s, {'voltage': s.sensor_stuck_voltage_v}, rails)}

    def update_settings(self, settings: SafetySettings) -> None:
        """New limits (a parameter change); the overdrive window takes its new bounds."""
        self.settings = settings
        self.window.max_s, self.window.cooldown_s = settings.overdrive_max_s, settings.overdrive_cooldown_s
        for d in self._stuck.values():
            d.hold_s, d.rails = settings.sensor_stuck_s, (settings.current_ratio_min, settings.current_ratio_max)
            d.thresholds = {k: v for k, v in (('voltage', settings.sensor_stuck_voltage_v),
                                              ('speed', settings.sensor_stuck_speed_radps)) if k in d.thresholds}

    # ---- state ---------------------------------------------------------------------------
    @property
    def faults(self) -> int:
        waiting = DEVICE_DETACHED if self.active and self.readings.analog_time is None else 0
        return self._latched | waiting | (0 if self.armed else NOT_ARMED)

    @property
    def cause(self) -> str:
        """The causes of the latched faults, oldest first; or why the outputs are held."""
        if self._latched:
            return '; '.join(c for b, c in self._causes.items() if self._latched & b)
        if not self.active:
            return 'inactive: outputs neutral'
        if self.readings.analog_time is None:
            return 'waiting for the first sensor readings: outputs neutral'
        if not self.armed:
            return self._causes.get(NOT_ARMED, 'not armed: waiting for a WinchCommand with arm=true')
        return ''

    def take_new_faults(self) -> List[Tuple[int, str]]:
        """Faults latched since the last call, (bit, cause): publish them at once."""
        new, self._new = self._new, []
        return new

    def take_log(self) -> List[str]:
        log, self._log = self._log, []
        return log

    def _trip(self, bit: int, cause: str) -> None:
        if not self._latched & bit:
            self._latched |= bit
            self._causes[bit] = cause
            self._new.append((bit, cause))

    # ---- lifecycle ---------------------------------------------------------------------
    def activate(self, t: float) -> None:
        """Outputs engaged at neutral; not armed until the controller arms."""
        self.active, self.armed = True, False
        self._t_encoder_from = t
        self._t_frame = None
        self._cmd = None
        self.window.reset()
        self._out = Outputs(engaged=True, faults=self.faults, cause=self.cause)

    def deactivate(self) -> None:
        self.active, self.armed = False, False
        self._cmd = None

    # ---- inputs ------------------------------------------------------------------------
    def on_command(self, t: float, main_v: float, storage_v: float, arm: bool, sequence: int) -> Optional[str]:
        """A WinchCommand; returns why it was refused, or None."""
        if not (math.isfinite(main_v) and math.isfinite(storage_v)):
            return f'refused command {sequence}: voltages must be numbers (main {main_v!r}, storage {storage_v!r})'
        if self._cmd is not None and sequence != self._cmd.sequence + 1:
            self.sequence_gaps += 1
        self._cmd = _Command(t, main_v, storage_v, sequence)
        if arm and self.active and not self.armed:
            self.armed = True
            self._latched &= ~COMMAND_STALE
            self._causes.pop(COMMAND_STALE, None)
            self._causes.pop(NOT_ARMED, None)
            self._log.append(f'armed by command {sequence}')
        return None

    def on_encoder(self, t: float, position: int, event_time_s: float) -> None:
        """An encoder event; t is when it was read (the device's time where known, else its arrival)."""
        r = self.readings
        if r.encoder_events and event_time_s > r.encoder_event_time_s:
            r.motor_speed_radps = ((int(position) - r.encoder_position) * 2.0 * math.pi / self.settings.counts_per_rev
                                   / (event_time_s - r.encoder_event_time_s))
        r.encoder_position, r.encoder_event_time_s = int(position), event_time_s
        r.encoder_events += 1
        r.encoder_time = t if r.encoder_time is None else max(r.encoder_time, t)

    def on_analog(self, t: float, main_ratio: float, storage_ratio: float, battery_sensor_v: float) -> None:
        """One InterfaceKit reading; t is when it was read (the device's time where known, else its arrival).

        Every check here runs on reading times, so readings delivered late in a burst (a loaded machine)
        are judged as they were taken, not as the executor got round to them."""
        s, r = self.settings, self.readings
        r.main_ratio, r.storage_ratio, r.battery_sensor_v = main_ratio, storage_ratio, battery_sensor_v
        dt = 0.0 if r.analog_time is None else min(max(t - r.analog_time, 0.0), 0.1)
        r.analog_time = t if r.analog_time is None else max(r.analog_time, t)
        self._detached.pop('analog', None)
        ok_main = self._range('main current sensor (1122) voltage ratio', main_ratio,
                              s.current_ratio_min, s.current_ratio_max)
        ok_storage = self._range('storage current sensor (1122) voltage ratio', storage_ratio,
                                 s.current_ratio_min, s.current_ratio_max)
        ok_batt = self._range('battery sensor (1135) volts', battery_sensor_v,
                              s.battery_sensor_min_v, s.battery_sensor_max_v)
        if ok_main:
            r.main_current_a = current_from_1122_ratio(main_ratio)
            self._check_main_current(t, dt)
            self._check_stuck(t, 'main', main_ratio, r.main_current_a,
                              {'voltage': self._out.main_applied_v, 'speed': self._motor_speed(t)})
            self._check_encoder(t)
        if ok_storage:
            r.storage_current_a = current_from_1122_ratio(storage_ratio)
            self._check_storage_speed(t, dt)
            self._check_stuck(t, 'storage', storage_ratio, r.storage_current_a,
                              {'voltage': self._out.storage_applied_v})
        if ok_batt:
            r.battery_v = voltage_from_1135(battery_sensor_v)
            self._check_battery(t)

    def _range(self, what: str, value: float, lo: float, hi: float) -> bool:
        if math.isfinite(value) and lo <= value <= hi:
            self._bad_sensors.pop(what, None)
            return True
        cause = f'{what} = {value!r} outside its valid range [{lo:g}, {hi:g}]'
        self._bad_sensors[what] = cause
        self._trip(SENSOR_RANGE, cause)
        return False

    def _check_main_current(self, t: float, dt: float) -> None:
        s, r = self.settings, self.readings
        i = abs(r.main_current_a)
        # a reading at the 1122's rail (+-37.9 A, saturated) is at least that current: above the peak
        if i > s.main_peak_a:
            self._over_peak_since = t if self._over_peak_since is None else self._over_peak_since
            self._over_peak_n += 1
            if self._over_peak_n >= s.main_peak_readings:
                self._trip(MAIN_OVERCURRENT, f'main current {r.main_current_a:.1f} A above the {s.main_peak_a:g} A '
                                             f'peak for {self._over_peak_n} readings '
                                             f'({t - self._over_peak_since:.3f} s)')
        else:
            self._over_peak_since, self._over_peak_n = None, 0
        # I^2 t against the continuous rating: winding heat as i^2 low-passed with the thermal time constant;
        # it may reach I_cont^2 (the rating) and no more, whatever the mix of peaks and pauses
        r.heat_a2 += (i * i - r.heat_a2) * min(1.0, dt / s.main_thermal_time_constant_s)
        if r.heat_a2 > s.main_cont_a ** 2:
            self._trip(MAIN_OVERCURRENT, f'main current I^2t: RMS {math.sqrt(r.heat_a2):.1f} A over the last '
                                         f'~{s.main_thermal_time_constant_s:g} s above the {s.main_cont_a:g} A '
                                         'continuous rating')

    def _check_storage_speed(self, t: float, dt: float) -> None:
        s, r = self.settings, self.readings
        # back-emf estimate of the storage motor speed: omega = (V - R i) / K_e (eq 3.24, quasi-static), with
        # V any voltage applied over the last storage_speed_lag_s: the least |omega| of that span
        v_lo, v_hi = self._storage_voltage_span(t)
        w_lo, w_hi = ((v - s.storage_resistance_ohm * r.storage_current_a) / s.storage_k_e_vs_per_rad
                      for v in (v_lo, v_hi))
        r.storage_speed_radps = 0.0 if w_lo <= 0.0 <= w_hi else (w_lo if w_lo > 0.0 else w_hi)
        if abs(r.storage_speed_radps) > s.storage_speed_limit_radps and not self.window.open:
            self._overspeed_since = t if self._overspeed_since is None else self._overspeed_since
            if t - self._overspeed_since >= s.storage_speed_hold_s:
                self._trip(STORAGE_OVERSPEED, f'storage motor speed {r.storage_speed_radps:.0f} rad/s (back-emf '
                                              f'estimate) above {s.storage_speed_limit_radps:g} rad/s')
        else:
            self._overspeed_since = None
        # a driven motor drawing no current has lost its load (belt slip): it runs away at free speed or more
        a = min(1.0, dt / s.storage_current_filter_s) if s.storage_current_filter_s > 0 else 1.0
        r.storage_current_filtered_a += a * (r.storage_current_a - r.storage_current_filtered_a)
        v = self._out.storage_applied_v
        if (s.storage_unloaded_current_a > 0 and abs(v) > s.storage_unloaded_voltage_v
                and abs(r.storage_current_filtered_a) < s.storage_unloaded_current_a):
            self._unloaded_since = t if self._unloaded_since is None else self._unloaded_since
            if t - self._unloaded_since >= s.storage_unloaded_hold_s:
                self._trip(STORAGE_OVERSPEED, f'storage drive unloaded (belt slip, motor running away): '
                                              f'{r.storage_current_filtered_a:.2f} A at {v:.1f} V for '
                                              f'{t - self._unloaded_since:.2f} s')
        else:
            self._unloaded_since = None

    def _storage_voltage_span(self, t: float) -> Tuple[float, float]:
        """Least and greatest storage voltage in effect over [t - storage_speed_lag_s, t] (the latest if none)."""
        start = t - self.settings.storage_speed_lag_s
        vs, before = [], None
        for tf, v in self._storage_v_hist:
            if tf <= start:
                before = v                 # in effect when the span began
            elif tf <= t:                  # a frame written after the reading cannot be in it
                vs.append(v)
        if before is not None:
            vs.append(before)
        if not vs:
            vs.append(self._out.storage_applied_v)
        return min(vs), max(vs)

    def _motor_speed(self, t: float) -> float:
        """Main motor speed from the encoder; a silent encoder (no event for 0.1 s) means standing still."""
        r = self.readings
        return r.motor_speed_radps if r.encoder_time is not None and t - r.encoder_time <= 0.1 else 0.0

    def _check_stuck(self, t: float, which: str, ratio: float, current_a: float, markers: Dict[str, float]) -> None:
        verdict = self._stuck[which].update(t, ratio, markers)
        if verdict is None:
            return
        moved = ' and '.join(f'the applied {which} voltage changed by {x:.1f} V' if k == 'voltage'
                             else f'the motor speed changed by {x:.0f} rad/s' for k, x in verdict.changes.items())
        self._trip(SENSOR_RANGE, f'{which} current sensor stuck at {current_a:.2f} A for {verdict.duration_s:.2f} s '
                                 f'(1122 ratio {ratio!r} identical over {verdict.readings} readings) while {moved}')

    def _check_encoder(self, t: float) -> None:
        """A reading that shows current must have an encoder event shortly before it (reading times)."""
        s, r = self.settings, self.readings
        last_enc = self._t_encoder_from if r.encoder_time is None else max(r.encoder_time, self._t_encoder_from)
        if abs(r.main_current_a) > s.encoder_stale_current_a and t - last_enc > s.encoder_stale_s and self.active:
            self._trip(ENCODER_STALE, f'no encoder event for {t - last_enc:.2f} s while the main current is '
                                      f'{r.main_current_a:.1f} A')

    def _check_battery(self, t: float) -> None:
        s, r = self.settings, self.readings
        if r.battery_v < s.battery_min_v:
            self._low_battery_since = t if self._low_battery_since is None else self._low_battery_since
            if t - self._low_battery_since >= s.battery_hold_s:
                self._trip(UNDERVOLTAGE, f'battery {r.battery_v:.2f} V below {s.battery_min_v:g} V '
                                         f'for {t - self._low_battery_since:.1f} s')
        else:
            self._low_battery_since = None

    def on_device(self, t: float, device: str, attached: bool, cause: str = '') -> None:
        """A device attached or went away (Phidget detach handler, or the sim seam fell silent)."""
        if attached:
            self._detached.pop(device, None)
        else:
            why = cause or f'{device} detached'
            self._detached[device] = why
            self._trip(DEVICE_DETACHED, why)

    def estop(self, t: float, origin: str) -> str:
        self._trip(ESTOP, f'e-stop by {origin or "unknown"}')
        self._log.append(f'e-stop by {origin or "unknown"} at t={t:.3f} s')
        return 'e-stop latched: outputs neutral'

    def rearm(self, t: float, origin: str) -> Tuple[bool, str]:
        """Clear the latched trips and the e-stop if no cause is present any more."""
        present = self.present_causes(t)
        if present:
            return False, 'rearm refused: ' + '; '.join(present)
        cleared = fault_names(self._latched & ~_CONTROLLER_LATCHES)
        self._latched &= _CONTROLLER_LATCHES
        for bit in list(self._causes):
            if not bit & _CONTROLLER_LATCHES:
                del self._causes[bit]
        self._t_encoder_from = max(self._t_encoder_from, t)   # the stale-encoder clock restarts
        self.armed = False
        self._causes[NOT_ARMED] = f'rearmed by {origin or "unknown"}: waiting for a WinchCommand with arm=true'
        self._log.append(f'rearmed by {origin or "unknown"}, cleared {", ".join(cleared) or "nothing"}')
        return True, f'rearmed (cleared {", ".join(cleared) or "nothing"}); outputs neutral until the controller arms'

    def present_causes(self, t: float) -> List[str]:
        """Conditions that still hold (they keep a trip from being cleared)."""
        s, r = self.settings, self.readings
        out = list(self._detached.values()) + list(self._bad_sensors.values())
        out += [f'{which} current sensor still stuck at ratio {d.stuck_value!r}' for which, d in self._stuck.items()
                if d.stuck_value is not None]
        if abs(r.main_current_a) > s.main_peak_a:
            out.append(f'main current {r.main_current_a:.1f} A above the peak')
        if r.heat_a2 > 0.8 * s.main_cont_a ** 2:
            out.append(f'main motor still hot: RMS {math.sqrt(r.heat_a2):.1f} A, rearm below '
                       f'{math.sqrt(0.8) * s.main_cont_a:.1f} A')
        if abs(r.storage_speed_radps) > s.storage_speed_limit_radps:
            out.append(f'storage speed {r.storage_speed_radps:.0f} rad/s above its limit')
        if not math.isnan(r.battery_v) and r.battery_v < s.battery_min_v + s.battery_rearm_margin_v:
            out.append(f'battery {r.battery_v:.2f} V below {s.battery_min_v + s.battery_rearm_margin_v:g} V')
        if r.analog_time is not None and t - r.analog_time > s.sensor_timeout_s:
            out.append(f'no analog reading for {t - r.analog_time:.2f} s')
        return out

    # ---- outputs -----------------------------------------------------------------------
    def check_timeouts(self, t: float) -> None:
        s, r = self.settings, self.readings
        if not self.active:
            return
        if self.armed and self._cmd is not None and t - self._cmd.t > s.watchdog_s:
            self.armed = False
            cause = (f'command stale: last WinchCommand {t - self._cmd.t:.3f} s ago (watchdog {s.watchdog_s:g} s); '
                     'waiting for arm=true')
            self._trip(COMMAND_STALE, cause)
        # before the first reading the outputs are held (not latched): the seam or devices may start later
        if r.analog_time is not None and t - r.analog_time > s.sensor_timeout_s:
            self.on_device(t, 'analog', False, f'no analog sensor reading for {t - r.analog_time:.2f} s '
                                               f'(timeout {s.sensor_timeout_s:g} s)')
        # the stale encoder is judged at each analog reading, on reading times (_check_encoder): a silent
        # seam or a starved delivery shows here as no analog reading (DEVICE_DETACHED), not as a stale encoder

    def frame(self, t: float) -> Outputs:
        """The outputs for the servo frame at time t (call every frame_s, and at once after a trip)."""
        s, r = self.settings, self.readings
        self.check_timeouts(t)
        dt = s.frame_s if self._t_frame is None else min(max(t - self._t_frame, 0.0), 5 * s.frame_s)
        self._t_frame = t
        battery = r.battery_v
        hold = not self.active or self.faults or self._cmd is None or not (math.isfinite(battery) and battery > 0)
        if hold:
            if self.window.open:
                self._log.append(self.window.update(t, False))
            out = Outputs(engaged=self.active, faults=self.faults, cause=self.cause)
        else:
            main, main_sat = limited_pulse(self._cmd.main_v, battery, s.main_limits)
            lo, hi = s.storage_limits.bounds()
            wanted, _ = limited_pulse(self._cmd.storage_v, battery, s.storage_limits, overdrive=True)
            note = (self.window.update(t, not lo <= wanted <= hi) if s.storage_limits.has_overdrive else None)
            if note:
                self._log.append(note)
            storage, storage_sat = limited_pulse(self._cmd.storage_v, battery, s.storage_limits,
                                                 overdrive=self.window.open)
            step = s.slew_us_per_s * dt
            main = slew(self._out.main_pulse_us, main, step)
            storage = slew(self._out.storage_pulse_us, storage, step)
            out = Outputs(main, storage, voltage_from_pulse(main, battery), voltage_from_pulse(storage, battery),
                          main_sat, storage_sat, True, self.faults, self.cause)
        self._out = out
        hist = self._storage_v_hist
        hist.append((t, out.storage_applied_v))
        while len(hist) > 1 and hist[1][0] <= t - s.storage_speed_lag_s - 1.0:
            hist.popleft()
        return out

    @property
    def outputs(self) -> Outputs:
        return self._out
