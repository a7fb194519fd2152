"""kite calibrate's maths and file (plain Python).

Each analog input reads value = gain * (datasheet reading - zero) in the driver (kite_winch_driver.calibration):
the 1122 line A = ratio / 0.0132 - 37.8787 and the 1135 line V = (volts - 2.5) / 0.0681 (kite_model.phidgets,
from the datasheets; the thesis 8.8 used them as printed) corrected on the day. From the driver's holds
(/winch_driver/jog: raw means, spread and drift over a few seconds):
  zero  = datasheet reading of the mean raw value with the drive neutral and the motor still (each 1122);
  gain  = meter / (datasheet reading - zero) for a known current (clamp meter on a locked capstan's cable) or
          the battery voltage on a meter (one point: the 1135's zero stays 0).
Readings that are not steady are refused with the reason.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import Any, Dict, Mapping, Optional

import yaml

from kite_model.phidgets import RATIO_PER_A, VOLT_PER_V, current_from_1122_ratio, voltage_from_1135

SUFFIX = '.calibration.yaml'
DRIVER = 'winch_driver'


class CalibrationError(ValueError):
    """A reading cannot be used; str() says which and why."""


@dataclass(frozen=True)
class Steadiness:
    current_std_a: float = 0.5        # 1122 noise is ~0.25 A rms (thesis 8.8: noisy); more is a drive or a fault
    current_drift_a: float = 0.2      # second half's mean minus the first's
    battery_std_v: float = 0.25
    battery_drift_v: float = 0.1
    still_counts: int = 8             # the motor must not turn during a hold (4096 counts per rev)
    zero_max_a: float = 5.0           # a zero beyond this is a fault, not an offset
    gain_tolerance: float = 0.1       # a gain beyond 1 +- this is a wrong reading or input
    gain_min_current_a: float = 1.0   # a gain from less current is mostly noise


@dataclass(frozen=True)
class Hold:
    """The numbers of one /winch_driver/jog answer (field names as kite_interfaces/srv/Jog)."""
    readings: int
    encoder_change_counts: int
    main_ratio_mean: float
    main_ratio_std: float
    storage_ratio_mean: float
    storage_ratio_std: float
    battery_sensor_mean_v: float
    battery_sensor_std_v: float
    drift_main_ratio: float
    drift_storage_ratio: float
    drift_battery_sensor_v: float

    @classmethod
    def from_response(cls, r) -> 'Hold':
        return cls(**{f: getattr(r, f) for f in cls.__dataclass_fields__})


def _check(what: str, std: float, drift: float, std_max: float, drift_max: float, unit: str) -> None:
    if not (math.isfinite(std) and math.isfinite(drift)):
        raise CalibrationError(f'{what}: no readings in the hold')
    if std > std_max:
        raise CalibrationError(f'{what} not steady: spread {std:.3f} {unit} (allowed {std_max:g} {unit}); is a drive '
                               'running, a connector loose, the sensor cable near a motor lead?')
    if abs(drift) > drift_max:
        raise CalibrationError(f'{what} drifting: {drift:+.3f} {unit} between the halves of the hold (allowed '
                               f'{drift_max:g} {unit}); let the sensors warm up (5 min) and try again')


def check_hold(h: Hold, st: Steadiness, currents=('main', 'storage'), battery: bool = True) -> None:
    """Refuse a hold whose readings are not steady or during which the motor turned."""
    if h.readings < 50:
        raise CalibrationError(f'only {h.readings} analog readings in the hold: is the InterfaceKit reporting?')
    if abs(h.encoder_change_counts) > st.still_counts:
        raise CalibrationError(f'the motor turned during the hold ({h.encoder_change_counts:+d} counts): hold the '
                               'capstan still (nobody pulling the tether, the drum locked for a gain)')
    for which in currents:
        std = getattr(h, f'{which}_ratio_std') / RATIO_PER_A
        drift = getattr(h, f'drift_{which}_ratio') / RATIO_PER_A
        _check(f'{which} current reading', std, drift, st.current_std_a, st.current_drift_a, 'A')
    if battery:
        _check('battery voltage reading', h.battery_sensor_std_v / VOLT_PER_V, h.drift_battery_sensor_v / VOLT_PER_V,
               st.battery_std_v, st.battery_drift_v, 'V')


def zeros(h: Hold, st: Steadiness = Steadiness()) -> Dict[str, float]:
    """The two 1122 zeros from a neutral hold."""
    check_hold(h, st)
    out = {}
    for which in ('main', 'storage'):
        zero = current_from_1122_ratio(getattr(h, f'{which}_ratio_mean'))
        if abs(zero) > st.zero_max_a:
            raise CalibrationError(f'the {which} current sensor reads {zero:+.2f} A with the drive neutral: beyond '
                                   f'{st.zero_max_a:g} A, a fault rather than an offset (the drive really neutral? the '
                                   'sensor powered?)')
        out[f'calibration.{which}_current_zero_a'] = round(zero, 4)
    return out


def _gain(what: str, meter: float, sensed: float, unit: str, st: Steadiness) -> float:
    if not (math.isfinite(meter) and meter != 0.0):
        raise CalibrationError(f'{what}: the meter reading {meter!r} {unit} is not a number')
    gain = meter / sensed
    if abs(gain - 1.0) > st.gain_tolerance:
        raise CalibrationError(f'{what}: meter {meter:g} {unit} against the sensor\'s {sensed:.3f} {unit} is a gain of '
                               f'{gain:.3f}, beyond 1 +- {st.gain_tolerance:g}: a wrong reading, the wrong sensor or '
                               'channel?')
    return round(gain, 5)


def battery_gain(h: Hold, meter_v: float, st: Steadiness = Steadiness(), zero_v: float = 0.0) -> float:
    """The 1135's gain from the battery voltage read on a meter during (or just before) a neutral hold."""
    check_hold(h, st, currents=())
    return _gain('battery voltage', meter_v, voltage_from_1135(h.battery_sensor_mean_v) - zero_v, 'V', st)


def current_gain(h: Hold, which: str, zero_a: float, meter_a: float, st: Steadiness = Steadiness()) -> float:
    """A 1122's gain from a hold with a known current through it (the clamp meter's reading)."""
    check_hold(h, st, currents=(which,), battery=False)
    sensed = current_from_1122_ratio(getattr(h, f'{which}_ratio_mean')) - zero_a
    if abs(sensed) < st.gain_min_current_a:
        raise CalibrationError(f'{which} current {sensed:+.2f} A in the hold: less than {st.gain_min_current_a:g} A '
                               'is too little for a gain (the capstan locked? the drive on?)')
    return _gain(f'{which} current', meter_a, sensed, 'A', st)


# ---- the file --------------------------------------------------------------------------------------------
def path_for(profile_path: str) -> str:
    """<profile>.calibration.yaml beside the profile file (its real location, not a symlink's)."""
    real = os.path.realpath(profile_path)
    stem = os.path.splitext(os.path.basename(real))[0]
    return os.path.join(os.path.dirname(real), stem + SUFFIX)


def document(values: Mapping[str, float], profile_path: str, backend: str, evidence: Mapping[str, Any],
             devices: Mapping[str, str], now: Optional[datetime] = None) -> Dict[str, Any]:
    now = now or datetime.now(timezone.utc)
    return {'calibrated_at': now.isoformat(timespec='seconds'), 'profile': os.path.realpath(profile_path),
            'backend': backend, 'devices': dict(devices), DRIVER: dict(values), 'readings': dict(evidence)}


def write(path: str, doc: Mapping[str, Any]) -> None:
    header = (f"# kite calibrate, {doc['calibrated_at']}: the winch driver's analog calibration for the profile\n"
              f"# {doc['profile']}; `kite up` loads it (the {DRIVER}: section) for that profile. Re-run\n"
              '# kite calibrate rather than editing it; the readings it was made from are kept below.\n')
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8') as f:
        f.write(header)
        yaml.safe_dump(dict(doc), f, sort_keys=False)
    os.replace(tmp, path)


def read(path: str) -> Dict[str, Any]:
    with open(path, encoding='utf-8') as f:
        doc = yaml.safe_load(f) or {}
    if not isinstance(doc, dict) or not isinstance(doc.get(DRIVER), dict):
        raise CalibrationError(f'{path}: not a kite calibrate file (no {DRIVER}: section)')
    return doc


def age_days(doc: Mapping[str, Any], now: Optional[datetime] = None) -> float:
    """Days since the calibration (inf if it has no readable date)."""
    try:
        when = datetime.fromisoformat(str(doc['calibrated_at']))
    except (KeyError, ValueError):
        return math.inf
    now = now or datetime.now(timezone.utc)
    return (now - when).total_seconds() / 86400.0
