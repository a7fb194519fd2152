"""`kite preflight --profile field|sim`: the checklist before a flight, against the running graph (kite up).

Each Phidget attached (serial, firmware), the live raw readings plausible (the currents at zero with the
drive neutral, the battery in range), the hardware failsafe on, the polarity jog (the main drive at
--jog-v for --jog-s: the winch unloaded, the operator confirms), the calibration loaded and not stale, the
cable length verified, the autopilot's heartbeat and GPS, disk space for the recording, the ROS domain and
discovery range. A table of PASS/WARN/FAIL with the reason and the fix; the same as JSON in --report (the
console shows it before LAUNCH on the field profile). Exit 0 only when nothing FAILs.
"""
from __future__ import annotations

import os
import shutil
import sys

from kite_common.yamlfile import ConfigError
from kite_tools.fieldday import calibration as cal
from kite_tools.fieldday import preflight as pf

ORIGIN = 'kite preflight'
DEFAULT_REPORT = '~/.local/state/kite/preflight.json'
PARAMS = ('backend', 'battery_min_v', 'battery_rearm_margin_v', 'require_hardware_failsafe')


def add_preflight_arguments(parser) -> None:
    parser.add_argument('--profile', default='sim', help='profile name (sim, field) or YAML file (as kite up)')
    parser.add_argument('--jog-v', type=float, default=2.0, help='main drive voltage of the polarity jog, V')
    parser.add_argument('--jog-s', type=float, default=0.4, help='how long the jog drives, s')
    parser.add_argument('--no-jog', action='store_true', help='skip the polarity jog (a WARN on the sim, FAIL in '
                        'the field)')
    parser.add_argument('--yes', action='store_true', help='the winch is unloaded and the capstan was watched: do not '
                        'ask (scripts, the simulator)')
    parser.add_argument('--record-dir', default='bags', help='where kite up --record will write (disk check)')
    parser.add_argument('--report', default=os.environ.get('KITE_PREFLIGHT_REPORT', DEFAULT_REPORT),
                        help=f'write the checklist as JSON here (default {DEFAULT_REPORT})')
    parser.add_argument('--wait-s', type=float, default=10.0, help='how long to wait for the graph\'s messages')


def _ask(text: str) -> str:
    print(text, flush=True)
    return sys.stdin.readline().strip().lower()


def _jog(client, args, facts: pf.Facts) -> None:
    if args.no_jog:
        facts.jog_skipped = '--no-jog'
        return
    if not args.yes and _ask('Polarity jog: the winch unloaded (tether off or slack), nobody at the capstan? '
                             '[y/N]') not in ('y', 'yes'):
        facts.jog_skipped = 'the operator did not confirm the winch is unloaded'
        return
    print(f'jogging the main drive at {args.jog_v:+.1f} V for {args.jog_s:g} s ...', flush=True)
    r = client.jog(args.jog_v, 0.0, args.jog_s, True, ORIGIN)
    if r is None:
        facts.jog_skipped = '/winch_driver/jog did not answer'
        return
    facts.jog = {'success': bool(r.success), 'message': r.message, 'encoder_change_counts': r.encoder_change_counts,
                 'main_current_mean_a': r.main_current_mean_a}
    if r.success and not args.yes:
        facts.operator_saw_payout = _ask('Did the capstan turn the pay-out way? [Y/n]') not in ('n', 'no')


def _calibration(profile, facts: pf.Facts) -> None:
    from kite_tools.bringup import calibration_overlay
    try:
        path, _ = calibration_overlay.find(profile.path, None)
    except ConfigError as exc:
        facts.calibration_error = str(exc)
        return
    facts.calibration_path = profile.calibration_path or path
    if os.path.exists(facts.calibration_path):
        try:
            facts.calibration = cal.read(facts.calibration_path)
        except (OSError, ValueError) as exc:
            facts.calibration_error = f'{facts.calibration_path}: {exc}'


def gather(client, profile, args) -> pf.Facts:
    from kite_tools.cli.field_client import as_dict
    f = pf.Facts(profile_path=profile.path)
    f.driver_state = client.driver_state()
    client.wait_for(lambda: client.get('sensors') is not None, args.wait_s)
    f.driver_diag = client.fresh_diag(args.wait_s)
    names = list(PARAMS)
    if f.driver_state:
        names += _calibration_names()
        f.params = client.params(names)
    f.backend = str(f.params.get('backend', profile.node('winch_driver').parameters.get('backend', '')))
    _calibration(profile, f)
    f.sensors = as_dict(client.get('sensors')) if client.get('sensors') is not None else None
    if f.driver_state in ('active', 'inactive'):
        r = client.jog(0.0, 0.0, 1.0, False, f'{ORIGIN} (readings at neutral)')   # 125 Hz means, not one reading
        if r is not None and r.success:
            f.neutral = {k: getattr(r, k) for k in ('main_current_mean_a', 'storage_current_mean_a',
                                                    'battery_voltage_mean_v', 'main_ratio_mean', 'storage_ratio_mean',
                                                    'readings', 'encoder_change_counts')}
    if f.driver_state == 'active':
        _jog(client, args, f)
    else:
        f.jog_skipped = f'the driver is {f.driver_state or "not on the graph"}'
    client.wait_for(lambda: client.get('link') is not None and client.get('glider') is not None, args.wait_s)
    f.link = as_dict(client.get('link')) if client.get('link') is not None else None
    f.glider = as_dict(client.get('glider')) if client.get('glider') is not None else None
    f.disk_path = os.path.abspath(args.record_dir if os.path.isdir(args.record_dir) else '.')
    f.disk_free_b = shutil.disk_usage(f.disk_path).free
    f.env = {k: os.environ.get(k, '') for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    return f


def _calibration_names():
    from kite_winch_driver.driver_params import DRIVER_PARAMS
    return [s.name for s in DRIVER_PARAMS if s.name.startswith('calibration.')]


def run_preflight(args) -> int:
    from kite_tools.bringup.profile import load_profile
    try:
        profile = load_profile(args.profile)
    except ConfigError as exc:
        print(f'kite preflight: {exc}', file=sys.stderr)
        return 2
    from kite_tools.cli.field_client import FieldClient
    client = FieldClient('kite_preflight')
    try:
        facts = gather(client, profile, args)
    finally:
        client.close()
    checks = pf.run_checks(facts)
    print(pf.table(checks))
    code = pf.exit_code(checks)
    report = os.path.expanduser(args.report)
    try:
        os.makedirs(os.path.dirname(os.path.abspath(report)), exist_ok=True)
        with open(report, 'w', encoding='utf-8') as fh:
            fh.write(pf.dumps(pf.report(checks, facts)))
        print(f'kite preflight: {"PASS" if code == 0 else "FAIL"}; checklist written to {report}')
    except OSError as exc:
        print(f'kite preflight: cannot write {report}: {exc}', file=sys.stderr)
    return code
