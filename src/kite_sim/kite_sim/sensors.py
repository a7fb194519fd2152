"""The Phidgets as the driver sees them (thesis 8.7, DESIGN.md section 4).

Encoder: HighSpeed Encoder 1047 on the main motor shaft, a 1024-cycle quadrature disc = 4096 counts per
motor revolution; it reports a position-change event at most every 8 ms (its 125 Hz data interval),
and only when the position changed, with the counts and the ms since the previous event.
Analog: InterfaceKit 8/8/8 inputs; the 1122 and 1135 formulas' inverses (kite_model.phidgets).
Gaussian noise (the thesis found the measurements noisy, 8.8) and quantisation to the ADC step
(10-bit-like: 0.001 of ratio, 5 mV; assumed), clamped to the sensor's 0..1 ratio / 0..5 V range.

A real prototype is not the datasheet: each sensor may read gain * true + offset (a zero offset and a gain
error, what `kite calibrate` measures), a current sensor may be mounted the other way and the encoder may
count down while the cable pays out (what `kite preflight` finds). Scenario keys sensors.*; all off by default.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, NamedTuple, Optional

import numpy as np

from kite_model.phidgets import (
    COUNTS_PER_REV,
    ENCODER_INTERVAL_S,
    counts_from_motor_angle,
    ratio_from_1122_current,
    sensor_v_from_1135_voltage,
)


class EncoderEvent(NamedTuple):
    position: int            # accumulated counts
    position_change: int     # counts since the previous event
    time_change_ms: float    # ms since the previous event
    event_time_s: float      # device time of this event


class AnalogReading(NamedTuple):
    main_current_ratio: float
    storage_current_ratio: float
    battery_sensor_v: float


class Encoder:
    """Samples the motor angle on the 8 ms grid and emits an event when the count changed."""

    def __init__(self, counts_per_rev: int = COUNTS_PER_REV, interval_s: float = ENCODER_INTERVAL_S,
                 reversed_: bool = False):
        self.cpr, self.interval_s = counts_per_rev, interval_s
        self.reported = 0            # position as last reported
        self.last_event_s = 0.0
        self.dropout = False
        self.sign = -1 if reversed_ else 1   # -1: wired so that it counts down while the cable pays out
        self.pending: List[EncoderEvent] = []

    def set_reversed(self, reversed_: bool) -> None:
        """Count the other way from now (the position reported so far is mirrored with it, no jump)."""
        sign = -1 if reversed_ else 1
        if sign != self.sign:
            self.reported, self.sign = -self.reported, sign

    def reset_to(self, angle_rad: float, t_s: float) -> None:
        self.reported = self.sign * counts_from_motor_angle(angle_rad, self.cpr)
        self.last_event_s = t_s

    def sample(self, t_s: float, angle_rad: float) -> Optional[EncoderEvent]:
        pos = self.sign * counts_from_motor_angle(angle_rad, self.cpr)
        if self.dropout or pos == self.reported:
            return None
        ev = EncoderEvent(pos, pos - self.reported, (t_s - self.last_event_s) * 1000.0, t_s)
        self.reported, self.last_event_s = pos, t_s
        self.pending.append(ev)
        return ev

    def sample_step(self, t0_s: float, s0_m: float, t1_s: float, s1_m: float, rad_per_m: float,
                    v0_mps: float, v1_mps: float) -> None:
        """Sample on the 8 ms grid within a step that paid the cable out from s0 to s1 at speeds v0, v1 at its
        ends; the motor angle is rad_per_m * s. Between the ends a cubic through both positions and speeds (a
        straight line gives the events a staircase speed that a fast filter reads as a tension swing)."""
        iv, h = self.interval_s, t1_s - t0_s
        n = math.floor(t0_s / iv + 1e-9) + 1
        while n * iv <= t1_s + 1e-9:
            tg = n * iv
            a = (tg - t0_s) / h
            a2, a3 = a * a, a * a * a      # cubic Hermite
            s = ((2 * a3 - 3 * a2 + 1) * s0_m + (a3 - 2 * a2 + a) * h * v0_mps + (3 * a2 - 2 * a3) * s1_m
                 + (a3 - a2) * h * v1_mps)
            self.sample(tg, rad_per_m * s)
            n += 1

    def take(self) -> List[EncoderEvent]:
        out, self.pending = self.pending, []
        return out


@dataclass(frozen=True)
class AnalogParams:
    current_noise_a: float = 0.25
    voltage_noise_v: float = 0.05
    ratio_step: float = 0.001
    volts_step: float = 0.005
    seed: int = 7
    # each sensor reads gain * (sign * true) + offset (the sign: a current sensor mounted the other way)
    main_current_offset_a: float = 0.0
    main_current_gain: float = 1.0
    main_current_reversed: bool = False
    storage_current_offset_a: float = 0.0
    storage_current_gain: float = 1.0
    storage_current_reversed: bool = False
    battery_offset_v: float = 0.0
    battery_gain: float = 1.0

    def sensed(self, main_a: float, storage_a: float, battery_v: float):
        """What the three sensors measure of the true values, before noise and quantisation."""
        sm = -1.0 if self.main_current_reversed else 1.0
        ss = -1.0 if self.storage_current_reversed else 1.0
        return (self.main_current_gain * sm * main_a + self.main_current_offset_a,
                self.storage_current_gain * ss * storage_a + self.storage_current_offset_a,
                self.battery_gain * battery_v + self.battery_offset_v)


def quantise(x: float, step: float, lo: float, hi: float) -> float:
    if step > 0.0:
        x = round(x / step) * step
    return lo if x < lo else (hi if x > hi else x)


class AnalogSensors:
    def __init__(self, params: AnalogParams = AnalogParams()):
        self.p = params
        self._rng = np.random.default_rng(params.seed)
        self.stuck_main: Optional[float] = None   # stuck_main_current fault: frozen ratio
        self.last: Optional[AnalogReading] = None

    def read(self, main_a: float, storage_a: float, battery_v: float) -> AnalogReading:
        p = self.p
        n = self._rng.standard_normal(3) if (p.current_noise_a > 0 or p.voltage_noise_v > 0) else (0, 0, 0)
        ratio, volts = ratio_from_1122_current, sensor_v_from_1135_voltage
        main_a, storage_a, battery_v = p.sensed(main_a, storage_a, battery_v)
        rm = quantise(ratio(main_a + p.current_noise_a * float(n[0])), p.ratio_step, 0.0, 1.0)
        rs = quantise(ratio(storage_a + p.current_noise_a * float(n[1])), p.ratio_step, 0.0, 1.0)
        vb = quantise(volts(battery_v + p.voltage_noise_v * float(n[2])), p.volts_step, 0.0, 5.0)
        if self.stuck_main is not None:
            rm = self.stuck_main
        self.last = AnalogReading(rm, rs, vb)
        return self.last

    def stick_main(self, stuck: bool) -> None:
        frozen = self.last.main_current_ratio if self.last else ratio_from_1122_current(0.0)
        self.stuck_main = frozen if stuck else None
