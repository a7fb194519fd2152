"""The driver's own short drives (plain Python): a neutral lead-in, the hold at the asked voltages, a neutral
run-out. kite preflight's polarity jog drives the main motor at a few volts for a fraction of a second;
kite calibrate holds neutral (the sensors' zeros) or drives a locked capstan (a known current on a clamp
meter). The readings of each phase are kept: raw means, spread and drift for the calibration, the signed
means and the encoder travel for the polarity check (polarity.py).
"""
from __future__ import annotations

import math
import statistics
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

from kite_winch_driver.safety_settings import JogSettings

LEAD_S = 0.3      # neutral before the hold: the baseline each mean is judged against
RUNOUT_S = 0.3    # neutral after it: the encoder's travel includes the coast down


@dataclass(frozen=True)
class JogRequest:
    main_voltage_v: float
    storage_voltage_v: float
    duration_s: float
    check_polarity: bool = False
    origin: str = ''

    @property
    def drives(self) -> bool:
        return self.main_voltage_v != 0.0 or self.storage_voltage_v != 0.0


@dataclass
class JogResult:
    success: bool
    message: str
    encoder_change_counts: int = 0
    readings: int = 0
    # over the hold, as the driver reports them (calibrated, signed): the polarity check's
    main_current_mean_a: float = math.nan
    storage_current_mean_a: float = math.nan
    battery_voltage_mean_v: float = math.nan
    # the raw readings' mean and spread: the calibration's
    main_ratio_mean: float = math.nan
    main_ratio_std: float = math.nan
    storage_ratio_mean: float = math.nan
    storage_ratio_std: float = math.nan
    battery_sensor_mean_v: float = math.nan
    battery_sensor_std_v: float = math.nan
    # second half's mean minus the first's: a drifting reading
    drift_main_ratio: float = math.nan
    drift_storage_ratio: float = math.nan
    drift_battery_sensor_v: float = math.nan
    # the neutral lead-in's means: the polarity check's zero
    main_baseline_a: float = math.nan
    storage_baseline_a: float = math.nan


def refusal(req: JogRequest, s: JogSettings, configured: bool, active: bool, driving_v: float, hardware_faults: str,
            motor_speed_radps: float, busy: bool) -> Optional[str]:
    """Why a jog cannot run now (None: it can). driving_v: the largest |voltage| the controller commands now
    with the driver armed (0: not armed, or armed at rest as after STOP)."""
    volts = (req.main_voltage_v, req.storage_voltage_v, req.duration_s)
    if not all(math.isfinite(v) for v in volts):
        return f'jog refused: voltages and duration must be numbers, got {volts}'
    worst = max(abs(req.main_voltage_v), abs(req.storage_voltage_v))
    if worst > s.max_voltage_v:
        return f'jog refused: {worst:g} V is above jog.max_voltage_v {s.max_voltage_v:g} V'
    if not 0.0 < req.duration_s <= s.max_duration_s:
        return f'jog refused: duration {req.duration_s:g} s must be in (0, jog.max_duration_s {s.max_duration_s:g}] s'
    if req.check_polarity and req.main_voltage_v == 0.0:
        return 'jog refused: a polarity check needs a main drive voltage'
    if busy:
        return 'jog refused: another jog is running'
    if not configured:
        return 'jog refused: the driver is not configured (no devices open)'
    if req.drives and not active:
        return 'jog refused: a drive needs the driver active (lifecycle activate)'
    if driving_v > 0.1:
        return (f'jog refused: the controller is driving the winch ({driving_v:.1f} V); put the controller in STOP '
                'first')
    if hardware_faults:
        return f'jog refused: latched trips: {hardware_faults}; rearm first'
    if abs(motor_speed_radps) > s.still_speed_radps:
        return (f'jog refused: the main motor turns at {motor_speed_radps:.1f} rad/s (still below '
                f'jog.still_speed_radps {s.still_speed_radps:g})')
    return None


def _mean(xs: List[float]) -> float:
    return statistics.fmean(xs) if xs else math.nan


def _std(xs: List[float]) -> float:
    return statistics.pstdev(xs) if len(xs) > 1 else math.nan


def _drift(xs: List[float]) -> float:
    half = len(xs) // 2
    return _mean(xs[half:]) - _mean(xs[:half]) if half else math.nan


@dataclass
class _Samples:
    main_a: List[float] = field(default_factory=list)
    storage_a: List[float] = field(default_factory=list)
    battery_v: List[float] = field(default_factory=list)
    main_ratio: List[float] = field(default_factory=list)
    storage_ratio: List[float] = field(default_factory=list)
    battery_sensor_v: List[float] = field(default_factory=list)

    def add(self, r) -> None:
        for name in ('main_ratio', 'storage_ratio', 'battery_sensor_v'):
            getattr(self, name).append(getattr(r, name))
        self.main_a.append(r.main_current_a)
        self.storage_a.append(r.storage_current_a)
        self.battery_v.append(r.battery_v)


class JogRun:
    """One jog from t0: command(t) is what to drive, note_*() collect, result() judges nothing (polarity does)."""

    def __init__(self, req: JogRequest, t0: float, count: Optional[int]):
        self.req, self.t0 = req, t0
        self.lead, self.hold = _Samples(), _Samples()
        # reported counts (events come on change); an unknown start is the first event's position less its change
        self.start_count: Optional[int] = None if count is None else int(count)
        self.last_count = self.start_count
        self.aborted = ''

    def phase(self, t: float) -> str:
        dt = t - self.t0
        if dt < LEAD_S:
            return 'lead'
        if dt < LEAD_S + self.req.duration_s:
            return 'hold'
        return 'runout' if dt < LEAD_S + self.req.duration_s + RUNOUT_S else 'done'

    def command(self, t: float) -> Tuple[float, float]:
        if self.phase(t) == 'hold':
            return self.req.main_voltage_v, self.req.storage_voltage_v
        return 0.0, 0.0

    def done(self, t: float) -> bool:
        return bool(self.aborted) or self.phase(t) == 'done'

    def note_analog(self, t: float, readings) -> None:
        ph = self.phase(t)
        if ph in ('lead', 'hold'):
            (self.lead if ph == 'lead' else self.hold).add(readings)

    def note_encoder(self, t: float, position: int, change: int = 0) -> None:
        ph = self.phase(t)
        if ph == 'lead':
            self.start_count = self.last_count = int(position)
        elif ph in ('hold', 'runout'):
            if self.start_count is None:
                self.start_count = int(position) - int(change)
            self.last_count = int(position)

    def result(self) -> JogResult:
        h = self.hold
        moved = 0 if self.start_count is None else self.last_count - self.start_count
        return JogResult(
            success=not self.aborted, message=self.aborted or 'hold done', encoder_change_counts=int(moved),
            readings=len(h.main_ratio), main_current_mean_a=_mean(h.main_a), storage_current_mean_a=_mean(h.storage_a),
            battery_voltage_mean_v=_mean(h.battery_v), main_ratio_mean=_mean(h.main_ratio),
            main_ratio_std=_std(h.main_ratio), storage_ratio_mean=_mean(h.storage_ratio),
            storage_ratio_std=_std(h.storage_ratio), battery_sensor_mean_v=_mean(h.battery_sensor_v),
            battery_sensor_std_v=_std(h.battery_sensor_v), drift_main_ratio=_drift(h.main_ratio),
            drift_storage_ratio=_drift(h.storage_ratio), drift_battery_sensor_v=_drift(h.battery_sensor_v),
            main_baseline_a=_mean(self.lead.main_a), storage_baseline_a=_mean(self.lead.storage_a))
