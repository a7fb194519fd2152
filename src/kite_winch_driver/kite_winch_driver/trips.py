"""The drive trips, each judged at an analog reading on its reading time: main over-current (peak and I^2t),
storage over-speed and unloaded drive, battery under-voltage and a stale encoder (plain Python).

Each latches its bit with a cause through the Latches and says, for rearm, whether its cause is still present.
"""
from __future__ import annotations

import math
from collections import deque
from typing import Deque, List, Optional, Tuple

from kite_model.contract import FAULT_ENCODER_STALE as ENCODER_STALE
from kite_model.contract import FAULT_MAIN_OVERCURRENT as MAIN_OVERCURRENT
from kite_model.contract import FAULT_STORAGE_OVERSPEED as STORAGE_OVERSPEED
from kite_model.contract import FAULT_UNDERVOLTAGE as UNDERVOLTAGE
from kite_winch_driver.safety_settings import SafetySettings
from kite_winch_driver.safety_state import Latches, Readings

# low-pass of the storage current for the unloaded check: its noise is 0.25 A rms
STORAGE_CURRENT_FILTER_S = 0.2


class MainCurrentTrip:
    """Main drive over-current: the peak for consecutive readings, and I^2t against the continuous rating."""

    def __init__(self, latches: Latches, readings: Readings):
        self.latches, self.r = latches, readings
        self.over_peak_since: Optional[float] = None
        self.over_peak_n = 0

    def check(self, s: SafetySettings, t: float, dt: float) -> None:
        r = self.r
        i = abs(r.main_current_a)
        # a reading at the 1122's rail (+-37.9 A, saturated) is at least that current: above the peak
        if i > s.main_peak_current_a:
            self.over_peak_since = t if self.over_peak_since is None else self.over_peak_since
            self.over_peak_n += 1
            if self.over_peak_n >= s.main_peak_readings:
                self.latches.trip(MAIN_OVERCURRENT, f'main current {r.main_current_a:.1f} A above the '
                                                    f'{s.main_peak_current_a:g} A peak for {self.over_peak_n} '
                                                    f'readings ({t - self.over_peak_since:.3f} s)')
        else:
            self.over_peak_since, self.over_peak_n = None, 0
        # winding heat as i^2 low-passed with the thermal time constant: at most I_cont^2, whatever the duty
        r.heat_a2 += (i * i - r.heat_a2) * min(1.0, dt / s.main_thermal_time_constant_s)
        if r.heat_a2 > s.main_continuous_current_a ** 2:
            self.latches.trip(MAIN_OVERCURRENT, f'main current I^2t: RMS {math.sqrt(r.heat_a2):.1f} A over the last '
                                                f'~{s.main_thermal_time_constant_s:g} s above the '
                                                f'{s.main_continuous_current_a:g} A continuous rating')

    def present(self, s: SafetySettings) -> List[str]:
        r, out = self.r, []
        if abs(r.main_current_a) > s.main_peak_current_a:
            out.append(f'main current {r.main_current_a:.1f} A above the peak')
        if r.heat_a2 > 0.8 * s.main_continuous_current_a ** 2:
            out.append(f'main motor still hot: RMS {math.sqrt(r.heat_a2):.1f} A, rearm below '
                       f'{math.sqrt(0.8) * s.main_continuous_current_a:.1f} A')
        return out


class StorageTrip:
    """Storage drive over-speed by its back-emf estimate, and a driven drive drawing no current (belt slip)."""

    def __init__(self, latches: Latches, readings: Readings):
        self.latches, self.r = latches, readings
        self.voltages: Deque[Tuple[float, float]] = deque()   # (frame time, applied storage voltage)
        self.overspeed_since: Optional[float] = None
        self.unloaded_since: Optional[float] = None

    def record(self, s: SafetySettings, t: float, applied_v: float) -> None:
        """A frame's applied voltage, kept as long as the speed estimate may look back."""
        hist = self.voltages
        hist.append((t, applied_v))
        while len(hist) > 1 and hist[1][0] <= t - s.storage_speed_lag_s - 1.0:
            hist.popleft()

    def check(self, s: SafetySettings, t: float, dt: float, applied_v: float, overdrive: bool) -> None:
        self._check_speed(s, t, applied_v, overdrive)
        self._check_unloaded(s, t, dt, applied_v)

    def _check_speed(self, s: SafetySettings, t: float, applied_v: float, overdrive: bool) -> None:
        r = self.r
        # omega = (V - R i) / K_e (eq 3.24, quasi-static), V any voltage of the lag span: the least |omega|
        v_lo, v_hi = self.voltage_span(s, t, applied_v)
        w_lo, w_hi = ((v - s.storage_resistance_ohm * r.storage_current_a) / s.storage_k_e_vs_per_rad
                      for v in (v_lo, v_hi))
        r.storage_speed_radps = 0.0 if w_lo <= 0.0 <= w_hi else (w_lo if w_lo > 0.0 else w_hi)
        if abs(r.storage_speed_radps) > s.storage_speed_limit_radps and not overdrive:
            self.overspeed_since = t if self.overspeed_since is None else self.overspeed_since
            if t - self.overspeed_since >= s.storage_speed_hold_s:
                self.latches.trip(STORAGE_OVERSPEED, f'storage motor speed {r.storage_speed_radps:.0f} rad/s '
                                                     f'(back-emf estimate) above {s.storage_speed_limit_radps:g} '
                                                     'rad/s')
        else:
            self.overspeed_since = None

    def _check_unloaded(self, s: SafetySettings, t: float, dt: float, v: float) -> None:
        r = self.r
        # a driven motor drawing no current has lost its load: it runs away at free speed or more
        r.storage_current_filtered_a += (min(1.0, dt / STORAGE_CURRENT_FILTER_S)
                                         * (r.storage_current_a - r.storage_current_filtered_a))
        if (s.storage_unloaded_current_a > 0 and abs(v) > s.storage_unloaded_voltage_v
                and abs(r.storage_current_filtered_a) < s.storage_unloaded_current_a):
            self.unloaded_since = t if self.unloaded_since is None else self.unloaded_since
            if t - self.unloaded_since >= s.storage_unloaded_hold_s:
                self.latches.trip(STORAGE_OVERSPEED, f'storage drive unloaded (belt slip, motor running away): '
                                                     f'{r.storage_current_filtered_a:.2f} A at {v:.1f} V for '
                                                     f'{t - self.unloaded_since:.2f} s')
        else:
            self.unloaded_since = None

    def voltage_span(self, s: SafetySettings, t: float, latest_v: float) -> Tuple[float, float]:
        """Least and greatest storage voltage in effect over [t - storage_speed_lag_s, t] (latest_v if none)."""
        start = t - s.storage_speed_lag_s
        vs, before = [], None
        for tf, v in self.voltages:
            if tf <= start:
                before = v                 # in effect when the span began
            elif tf <= t:                  # a frame written after the reading cannot be in it
                vs.append(v)
        if before is not None:
            vs.append(before)
        if not vs:
            vs.append(latest_v)
        return min(vs), max(vs)

    def present(self, s: SafetySettings) -> List[str]:
        r = self.r
        if abs(r.storage_speed_radps) > s.storage_speed_limit_radps:
            return [f'storage speed {r.storage_speed_radps:.0f} rad/s above its limit']
        return []


class BatteryTrip:
    """Battery below its minimum for the hold time; rearm needs a margin above it."""

    def __init__(self, latches: Latches, readings: Readings):
        self.latches, self.r = latches, readings
        self.low_since: Optional[float] = None

    def check(self, s: SafetySettings, t: float) -> None:
        r = self.r
        if r.battery_v < s.battery_min_v:
            self.low_since = t if self.low_since is None else self.low_since
            if t - self.low_since >= s.battery_hold_s:
                self.latches.trip(UNDERVOLTAGE, f'battery {r.battery_v:.2f} V below {s.battery_min_v:g} V '
                                                f'for {t - self.low_since:.1f} s')
        else:
            self.low_since = None

    def present(self, s: SafetySettings) -> List[str]:
        r, least = self.r, s.battery_min_v + s.battery_rearm_margin_v
        if not math.isnan(r.battery_v) and r.battery_v < least:
            return [f'battery {r.battery_v:.2f} V below {least:g} V']
        return []


class EncoderStaleTrip:
    """A reading that shows main current must have an encoder event shortly before it (reading times)."""

    def __init__(self, latches: Latches, readings: Readings):
        self.latches, self.r = latches, readings
        self.since = 0.0          # the stale clock starts here (activation, rearm)

    def check(self, s: SafetySettings, t: float, active: bool) -> None:
        r = self.r
        last = self.since if r.encoder_time is None else max(r.encoder_time, self.since)
        if abs(r.main_current_a) > s.encoder_stale_current_a and t - last > s.encoder_stale_s and active:
            self.latches.trip(ENCODER_STALE, f'no encoder event for {t - last:.2f} s while the main current is '
                                             f'{r.main_current_a:.1f} A')
