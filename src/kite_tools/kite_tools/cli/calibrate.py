"""`kite calibrate --profile field|sim`: the analog inputs' zeros and gains on the day, against the running
graph (kite up), written beside the profile (<profile>.calibration.yaml, which kite up loads) and applied to
the running driver (lifecycle deactivate, set, activate).

1. zero: the drive neutral, the motor still: each 1122 sampled over --zero-s seconds (its zero);
2. battery: the voltage read on a meter (--battery-v, or asked): the 1135's gain;
3. gains (unless --skip-gain): the zeros are applied to the driver first; then, with the capstan locked, the
   driver holds the main drive at --hold-main-v and the storage drive at --hold-storage-v; the clamp meter's
   reading of each current gives its gain. The main hold stays well below the 3 A (encoder_stale_current_a) at
   which the stale-encoder trip wants a locked capstan to move: that trip is not loosened for a calibration.
Readings that are not steady are refused with the reason (exit 1). Questions are lines on stdout, answers
lines on stdin (a script can drive it).
"""
from __future__ import annotations

import math
import sys
from typing import Dict, Optional

from kite_common.yamlfile import ConfigError
from kite_tools.fieldday import calibration as cal

ORIGIN = 'kite calibrate'


def add_calibrate_arguments(parser) -> None:
    parser.add_argument('--profile', default='sim', help='profile name (sim, field) or YAML file (as kite up)')
    parser.add_argument('--zero-s', type=float, default=3.0, help='seconds of the neutral hold (zeros)')
    parser.add_argument('--battery-v', type=float, help='battery voltage on the meter, V (else asked)')
    parser.add_argument('--skip-gain', action='store_true', help='keep the current gains (no locked-capstan hold)')
    parser.add_argument('--hold-main-v', type=float, default=0.25,
                        help='main drive voltage of the locked-capstan hold, V (0.25 V: ~1.4 A through R = 0.177 ohm, '
                             'well below the 3 A at which the stale-encoder trip wants the encoder to move)')
    parser.add_argument('--hold-storage-v', type=float, default=2.0,
                        help='storage drive voltage of its hold, V (2 V: ~4.3 A through R = 0.46 ohm)')
    parser.add_argument('--hold-s', type=float, default=10.0,
                        help='seconds of each gain hold (<= jog.max_duration_s; 10 s: the mean of a 1.4 A hold within '
                             '0.5 %% of its noise)')
    parser.add_argument('--no-apply', action='store_true', help='only write the file; do not set the running driver')
    parser.add_argument('--yes', action='store_true', help='do not wait for Enter before each step')


def ask(text: str) -> str:
    """A question on its own line; the answer is the next line of stdin ('' at its end)."""
    print(text, flush=True)
    return sys.stdin.readline().strip()


def ask_number(text: str, given: Optional[float] = None) -> Optional[float]:
    """A number (given, or asked up to three times); None for 'skip' or the end of input."""
    if given is not None:
        return float(given)
    for _ in range(3):
        answer = ask(text)
        if answer.lower() in ('', 'skip', 's'):
            return None
        try:
            value = float(answer)
        except ValueError:
            print(f'  {answer!r} is not a number', flush=True)
            continue
        if math.isfinite(value):
            return value
    return None


def _hold(client, main_v: float, storage_v: float, duration_s: float, what: str) -> cal.Hold:
    print(f'{what}: holding main {main_v:+.2f} V, storage {storage_v:+.2f} V for {duration_s:g} s ...', flush=True)
    r = client.jog(main_v, storage_v, duration_s, False, f'{ORIGIN} ({what})')
    if r is None:
        raise cal.CalibrationError(f'{what}: /winch_driver/jog did not answer (is the driver up?)')
    if not r.success:
        raise cal.CalibrationError(f'{what}: {r.message}')
    return cal.Hold.from_response(r)


def _gain(client, args, which: str, zero_a: float, evidence: Dict) -> Optional[float]:
    volts = (args.hold_main_v, 0.0) if which == 'main' else (0.0, args.hold_storage_v)
    hold = _hold(client, *volts, args.hold_s, f'{which} gain')
    meter = ask_number(f'{which} current on the clamp meter during that hold, A (Enter: skip):')
    if meter is None:
        print(f'  {which} gain kept', flush=True)
        return None
    gain = cal.current_gain(hold, which, zero_a, meter)
    evidence[f'{which}_gain'] = {'hold': hold.__dict__, 'clamp_meter_a': meter, 'volts': volts}
    print(f'  {which} current gain {gain:.4f}', flush=True)
    return gain


def _measure(client, args) -> Dict:
    """The steps; returns {'values': ..., 'evidence': ...}."""
    evidence: Dict = {}
    if not args.yes:
        ask('Zero: drive neutral, motor still (nobody on the tether), sensors on for 5 min. Enter to start:')
    hold = _hold(client, 0.0, 0.0, args.zero_s, 'zero')
    values = cal.zeros(hold)
    evidence['zero'] = hold.__dict__
    print('  zeros: ' + ', '.join(f'{k} {v:+.3f} A' for k, v in values.items()), flush=True)
    meter_v = ask_number('Battery voltage on the meter, V (Enter: skip):', args.battery_v)
    if meter_v is not None:
        values['calibration.battery_voltage_zero_v'] = 0.0
        values['calibration.battery_voltage_gain'] = cal.battery_gain(hold, meter_v)
        evidence['battery'] = {'meter_v': meter_v, 'sensor_v': hold.battery_sensor_mean_v}
        print(f"  battery gain {values['calibration.battery_voltage_gain']:.4f}", flush=True)
    if not args.skip_gain:
        if not args.no_apply:
            print('  zeros: ' + _apply(client, values), flush=True)   # the holds' trips judge calibrated currents
        answer = '' if args.yes else ask('Gains: lock the capstan (drum pin), clamp meter on the main motor lead. '
                                         'Enter to start, or "skip":')
        if answer.lower() not in ('skip', 's'):
            for which in ('main', 'storage'):
                gain = _gain(client, args, which, values[f'calibration.{which}_current_zero_a'], evidence)
                if gain is not None:
                    values[f'calibration.{which}_current_gain'] = gain
            if not args.yes:
                ask('Unlock the capstan. Enter when done:')
    return {'values': values, 'evidence': evidence}


def _apply(client, values: Dict[str, float]) -> str:
    """Deactivate, set, activate: the calibration is fixed while the driver is active."""
    from lifecycle_msgs.msg import Transition
    if client.driver_state() == 'active' and not client.lifecycle(Transition.TRANSITION_DEACTIVATE):
        return 'could not deactivate the driver: restart kite up to load the file'
    refused = client.set_params(values)
    active = client.lifecycle(Transition.TRANSITION_ACTIVATE)
    if refused:
        return 'the driver refused: ' + '; '.join(f'{k}: {v}' for k, v in refused.items())
    return 'applied to the running driver' + ('' if active else ' (it did not activate again: see its log)')


def run_calibrate(args) -> int:
    from kite_tools.bringup import calibration_overlay
    from kite_tools.bringup.profile import load_profile
    try:
        profile = load_profile(args.profile)
        path, _ = calibration_overlay.find(profile.path, None)
    except ConfigError as exc:
        print(f'kite calibrate: {exc}', file=sys.stderr)
        return 2
    from kite_tools.cli.field_client import FieldClient
    client = FieldClient('kite_calibrate')
    try:
        state = client.driver_state()
        if state != 'active':
            print(f'kite calibrate: the winch driver is {state or "not on the graph"}; start kite up --profile '
                  f'{args.profile} first', file=sys.stderr)
            return 1
        try:
            got = _measure(client, args)
        except cal.CalibrationError as exc:
            print(f'kite calibrate: refused: {exc}', file=sys.stderr)
            return 1
        diag = client.fresh_diag(10.0) or {'values': {}}
        devices = {k: v for k, v in diag['values'].items() if k.startswith('device.')}
        backend = client.params(['backend']).get('backend', '')
        cal.write(path, cal.document(got['values'], profile.path, backend, got['evidence'], devices))
        print(f'kite calibrate: wrote {path}', flush=True)
        print('kite calibrate: ' + ('not applied (--no-apply)' if args.no_apply else _apply(client, got['values'])))
        return 0
    finally:
        client.close()
