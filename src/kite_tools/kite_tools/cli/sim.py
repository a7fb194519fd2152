"""`kite sim`: a scenario run headless (sim core, sensor models, estimator, controller; no DDS).

    kite sim --scenario thesis-6.2 --duration 300 --set controller.mode=adaptive --json out.json

--set takes the scenario's dotted keys (wind.speed_mps=24, winch.gear_ratio=2), the controller's
settings (controller.cycle.deploy_current_a=25, controller.mode=auto|adaptive) and estimator=lag|kalman.
"""
from __future__ import annotations

import argparse
import json
import sys

from kite_common.yamlfile import ConfigError


def add_sim_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--scenario', required=True, help='scenario name (src/kite_sim/scenarios) or YAML path')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help="simulated seconds (default: the scenario's duration_s)")
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE', dest='overrides',
                        help='override a scenario key, e.g. wind.speed_mps=24, controller.mode=adaptive, '
                             'estimator=kalman (repeatable)')
    parser.add_argument('--skip-cycles', type=int, default=1, metavar='N',
                        help='warm-up cycles left out of the means (default 1: the first starts off the relay)')
    parser.add_argument('--json', metavar='OUT', help="write the summary as JSON to OUT ('-' for stdout)")
    parser.add_argument('--cycles', action='store_true', help='include every cycle in the JSON')


def run_sim(args: argparse.Namespace) -> int:
    from kite_tools.batch import run
    try:
        result = run(args.scenario, args.duration, args.overrides, skip_cycles=args.skip_cycles)
    except (ConfigError, ValueError) as exc:
        print(f'kite sim: {exc}', file=sys.stderr)
        return 2
    out = dict(result.summary)
    if args.cycles:
        out['cycle_list'] = [c.as_dict() for c in result.cycles]
    text = json.dumps(out, indent=2, allow_nan=False, default=str)
    if args.json == '-':
        print(text)
    elif args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            f.write(text + '\n')
    s = result.summary
    print(f"{s['scenario']} ({s['mode']}, {s['duration_s']:g} s): {s['cycles']} cycles, "
          f"mech {s['mean_mech_power_w']:.1f} W, elec {s['mean_elec_power_w']:.1f} W, "
          f"efficiency {100 * s['efficiency']:.0f} %, crashed={s['crashed']} stalled={s['stalled']} "
          f"slack={s['slack']}, realtime x{s['realtime_factor']:.0f}", file=sys.stderr)
    return 0
