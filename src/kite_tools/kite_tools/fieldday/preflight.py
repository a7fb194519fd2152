"""kite preflight's checks (plain Python): each takes the facts gathered from the graph and the machine and
says PASS, WARN or FAIL with the reason and the fix. Exit 0 only when nothing FAILs.

On the phidget backend (the field) a missing hardware failsafe, calibration or polarity check FAILs; on the
sim backend, where the simulator stands in for them, the same is a WARN.
"""
from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from typing import Any, Callable, Dict, List, Mapping, Optional

from kite_tools.fieldday import calibration as cal

PASS, WARN, FAIL = 'PASS', 'WARN', 'FAIL'
GIB = 1024 ** 3
NEUTRAL_CURRENT_MAX_A = 0.5        # a calibrated 1122 with the drive neutral reads its noise (0.25 A rms) only
BATTERY_MAX_V = 29.0               # a 24 V lead-acid bank on charge is below this
DISK_FAIL_B, DISK_WARN_B = GIB // 2, 2 * GIB   # a bag of the whole graph grows ~1 MB/s (docs/recording.md)
CALIBRATION_MAX_AGE_DAYS = 30.0
STILL_COUNTS = 8                   # encoder counts a still winch may show in a neutral hold (4096 per rev)


@dataclass
class Check:
    name: str
    status: str
    reason: str
    fix: str = ''


@dataclass
class Facts:
    profile_path: str
    backend: str = ''
    driver_state: str = ''                       # lifecycle label, '' if the driver did not answer
    driver_diag: Optional[Dict[str, Any]] = None   # {'level', 'message', 'values'}
    sensors: Optional[Dict[str, Any]] = None       # the newest /winch/sensors, as a dict
    neutral: Optional[Dict[str, Any]] = None       # a neutral hold's means (/winch_driver/jog at 0 V)
    params: Dict[str, Any] = field(default_factory=dict)
    jog: Optional[Dict[str, Any]] = None           # the polarity jog's answer, as a dict
    jog_skipped: str = ''                          # why it was not run
    operator_saw_payout: Optional[bool] = None     # the operator's look at the capstan (None: not asked)
    calibration_path: str = ''
    calibration: Optional[Dict[str, Any]] = None
    calibration_error: str = ''
    link: Optional[Dict[str, Any]] = None          # /glider/link
    glider: Optional[Dict[str, Any]] = None        # /glider/state
    disk_path: str = '.'
    disk_free_b: int = 0
    env: Dict[str, str] = field(default_factory=dict)
    now: datetime = field(default_factory=lambda: datetime.now(timezone.utc))

    @property
    def on_field(self) -> bool:
        return self.backend == 'phidget'

    def diag(self, key: str, default: str = '') -> str:
        return str((self.driver_diag or {}).get('values', {}).get(key, default))


def _hard(f: Facts) -> str:
    """FAIL in the field, WARN on the simulator (where the simulator stands in for it)."""
    return FAIL if f.on_field else WARN


def check_driver(f: Facts) -> Check:
    if not f.driver_state:
        return Check('winch driver', FAIL, 'no /winch_driver on the graph', 'start the graph: kite up --profile ...')
    msg = (f.driver_diag or {}).get('message', '')
    if f.driver_state != 'active':
        return Check('winch driver', FAIL, f'{f.driver_state}: {msg}', 'see the reason; kite up activates the driver')
    faults = f.diag('faults', 'none')
    # COMMAND_STALE and NOT_ARMED clear when the controller arms: not a trip
    hard = [x for x in faults.split(',') if x and x not in ('none', 'NOT_ARMED', 'COMMAND_STALE')]
    if hard:
        return Check('winch driver', FAIL, f'latched: {msg}', 'clear the cause, then rearm (console REARM)')
    return Check('winch driver', PASS, f'active, backend {f.backend}, faults {faults}')


def check_devices(f: Facts) -> Check:
    devices = {k[len('device.'):]: v for k, v in (f.driver_diag or {}).get('values', {}).items()
               if k.startswith('device.')}
    if not devices:
        return Check('devices', FAIL, 'the driver reports no attached device', 'plug in the Phidgets; see the log')
    return Check('devices', PASS, '; '.join(str(v) for v in devices.values()))


def check_failsafe(f: Facts) -> Check:
    state = f.diag('hardware_failsafe', 'unknown')
    if state.startswith('on'):
        return Check('hardware failsafe', PASS, state)
    if state.startswith('sim'):
        return Check('hardware failsafe', PASS, state)
    return Check('hardware failsafe', _hard(f), state, 'update the 1061 firmware (Phidget Control Panel); keep the '
                 'battery-line e-stop in reach; the Sabertooth R/C timeout on (DIP switch)')


def _neutral_means(f: Facts) -> Dict[str, Any]:
    """The currents, battery and raw ratios with the drive neutral: a hold's means, else one /winch/sensors."""
    if f.neutral is not None:
        n = f.neutral
        return {'main_current_a': n['main_current_mean_a'], 'storage_current_a': n['storage_current_mean_a'],
                'battery_voltage_v': n['battery_voltage_mean_v'], 'main_sensor_ratio': n['main_ratio_mean'],
                'storage_sensor_ratio': n['storage_ratio_mean'], 'what': f"mean of {n['readings']} readings"}
    return {**(f.sensors or {}), 'what': 'one reading'}


def check_readings(f: Facts) -> List[Check]:
    if f.sensors is None and f.neutral is None:
        return [Check('sensor readings', FAIL, 'no /winch/sensors', 'is the driver configured and the IfKit on?')]
    s, out = _neutral_means(f), []
    moved = abs(int((f.neutral or {}).get('encoder_change_counts', 0)))
    if moved > STILL_COUNTS:
        out.append(Check('winch still at neutral', FAIL, f'the capstan turned {moved} counts in the 1 s neutral hold: '
                         'something pulls the tether, so a current flows', 'take the load off the tether (glider '
                         'held, cable slack), then check again'))
    for which in ('main', 'storage'):
        i = s.get(f'{which}_current_a', math.nan)
        ok = math.isfinite(i) and abs(i) <= NEUTRAL_CURRENT_MAX_A
        out.append(Check(f'{which} current at neutral', PASS if ok else FAIL,
                         f'{i:+.2f} A (raw ratio {s.get(f"{which}_sensor_ratio", math.nan):.4f}, {s["what"]})',
                         '' if ok else f'more than {NEUTRAL_CURRENT_MAX_A} A with the drive neutral: run kite '
                                       'calibrate, or check the sensor and its channel'))
    v, lo = s.get('battery_voltage_v', math.nan), float(f.params.get('battery_min_v', 18.0)) + \
        float(f.params.get('battery_rearm_margin_v', 1.0))
    ok = math.isfinite(v) and lo <= v <= BATTERY_MAX_V
    out.append(Check('battery', PASS if ok else FAIL, f'{v:.2f} V (needs {lo:g}..{BATTERY_MAX_V:g} V)',
                     '' if ok else 'charge the battery, or check the 1135 and its channel'))
    return out


def check_polarity(f: Facts) -> Check:
    if f.jog is None:
        return Check('polarity jog', _hard(f), f'not run: {f.jog_skipped}', 'run kite preflight without --no-jog')
    if not f.jog.get('success'):
        return Check('polarity jog', FAIL, f.jog.get('message', ''), 'set the parameter named, restart, run again')
    if f.operator_saw_payout is False:
        return Check('polarity jog', FAIL, 'the capstan turned the reel-in way, yet the encoder and the current say '
                     'pay-out: the drive and both sensors are reversed', 'set polarity.main_servo_reversed, '
                     'polarity.encoder_reversed and polarity.main_current_reversed (or swap the motor leads)')
    return Check('polarity jog', PASS, f.jog.get('message', ''))


def check_calibration(f: Facts) -> Check:
    if f.calibration_error:
        return Check('calibration', FAIL, f.calibration_error, 'run kite calibrate --profile ...')
    if f.calibration is None:
        return Check('calibration', _hard(f), f'none beside the profile ({f.calibration_path}): the datasheet '
                     'constants', 'run kite calibrate --profile ...')
    age = cal.age_days(f.calibration, f.now)
    wrong = {k: (v, f.params.get(k)) for k, v in f.calibration[cal.DRIVER].items()
             if f.params.get(k) is None or abs(float(f.params[k]) - float(v)) > 1e-9}
    if wrong:
        return Check('calibration', FAIL, f'the driver runs other values than {f.calibration_path}: ' + ', '.join(
            f'{k} {d!r} (file {v!r})' for k, (v, d) in wrong.items()), 'restart kite up with the profile')
    if age > CALIBRATION_MAX_AGE_DAYS:
        return Check('calibration', _hard(f), f'{f.calibration_path} is {age:.0f} days old (more than '
                     f'{CALIBRATION_MAX_AGE_DAYS:g})', 'run kite calibrate again')
    return Check('calibration', PASS, f'{f.calibration_path}, {age:.1f} days old, loaded')


def check_cable(f: Facts) -> Check:
    s = f.sensors or {}
    length = f.diag('cable_length_m', '?')
    if s.get('cable_length_unverified') or f.diag('cable_length_unverified') == 'True':
        return Check('cable length', FAIL, f'{length} m restored after a restart, not confirmed ('
                     f'{f.diag("cable_length_restored_from")})', 'measure it; kite cable --confirm if the capstan has '
                     'not turned since, else kite cable --set M (or the console)')
    store = f.diag('cable_length_store', '')
    if length.startswith('unknown'):
        return Check('cable length', WARN, f'{length}; {store}', 'no encoder reading yet: is the 1047 attached? set '
                     'the length once the capstan has turned (kite cable --set M)')
    if store.startswith('not kept'):
        return Check('cable length', WARN, f'{length} m; {store}', 'set cable.store_path (the field profile does)')
    return Check('cable length', PASS, f'{length} m; {store}')


def check_autopilot(f: Facts) -> List[Check]:
    link, g = f.link, f.glider
    ok = bool(link and link.get('connected'))
    beat = Check('autopilot heartbeat', PASS if ok else FAIL,
                 f"connected on {link.get('fcu_url')}, last {link.get('last_heartbeat_age_s', math.inf):.1f} s ago"
                 if ok else ('no /glider/link' if link is None else f"no heartbeat on {link.get('fcu_url')}"),
                 '' if ok else 'autopilot powered? radio paired? mavlink_bridge.fcu_url right?')
    lat, lon = (g or {}).get('latitude_deg', math.nan), (g or {}).get('longitude_deg', math.nan)
    fix = math.isfinite(lat) and math.isfinite(lon) and (lat, lon) != (0.0, 0.0)
    gps = Check('GPS', PASS if fix else FAIL, f'{lat:.6f}, {lon:.6f}' if fix else 'no position from the autopilot',
                '' if fix else 'wait for the GPS fix (open sky), check the GPS lead')
    return [beat, gps]


def check_disk(f: Facts) -> Check:
    free = f.disk_free_b
    status = PASS if free >= DISK_WARN_B else (WARN if free >= DISK_FAIL_B else FAIL)
    return Check('disk for the recording', status, f'{free / GIB:.1f} GiB free in {f.disk_path}',
                 '' if status == PASS else 'free space or record elsewhere (kite up --record DIR)')


def check_ros(f: Facts) -> Check:
    domain = f.env.get('ROS_DOMAIN_ID', '') or '0 (unset)'
    rng = f.env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', '') or 'unset (SUBNET)'
    text = f'ROS_DOMAIN_ID {domain}, discovery range {rng}'
    if rng == 'LOCALHOST':
        return Check('ROS domain', PASS, text + ': traffic stays on this machine')
    return Check('ROS domain', WARN, text + ': the graph is visible on the network', 'use a ROS_DOMAIN_ID nobody '
                 'else on the field network uses (docs/field-day.md), or LOCALHOST on one machine')


def check_limits(f: Facts) -> Check:
    limits = f.diag('limits', 'as the profile')
    return Check('trip limits', PASS if limits == 'as the profile' else WARN, limits,
                 '' if limits == 'as the profile' else 'restart kite up to return to the profile')


CHECKS: List[Callable[[Facts], Any]] = [check_driver, check_devices, check_failsafe, check_readings, check_polarity,
                                        check_calibration, check_cable, check_autopilot, check_disk, check_ros,
                                        check_limits]


def run_checks(f: Facts) -> List[Check]:
    out: List[Check] = []
    for fn in CHECKS:
        got = fn(f)
        out += got if isinstance(got, list) else [got]
    return out


def exit_code(checks: List[Check]) -> int:
    return 1 if any(c.status == FAIL for c in checks) else 0


def table(checks: List[Check]) -> str:
    width = max(len(c.name) for c in checks)
    lines = [f'{"check":{width}s}  result  reason / fix']
    for c in checks:
        lines.append(f'{c.name:{width}s}  {c.status:6s}  {c.reason}')
        if c.fix:
            lines.append(f'{"":{width}s}          fix: {c.fix}')
    return '\n'.join(lines)


def report(checks: List[Check], f: Facts) -> Dict[str, Any]:
    return {'format': 'kite preflight 1', 'time': f.now.isoformat(timespec='seconds'), 'profile': f.profile_path,
            'backend': f.backend, 'passed': exit_code(checks) == 0,
            'counts': {s: sum(c.status == s for c in checks) for s in (PASS, WARN, FAIL)},
            'checks': [asdict(c) for c in checks]}


def dumps(doc: Mapping[str, Any]) -> str:
    return json.dumps(doc, indent=1)
