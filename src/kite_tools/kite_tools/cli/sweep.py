"""`kite sweep`: a scenario over axes of its keys, every run a deterministic batch run, on Dask.

    kite sweep --scenario thesis-6.4c --grid wind.speed_mps=18,20,22,25,28 --grid controller.mode=auto,adaptive \\
        --workers 2 --out sweeps/curve
    kite sweep --scenario thesis-6.4c --grid wind.speed_mps=14:30:1 --grid wind.seed=1,2,3 \\
        --set wind.noise_psd=[0.05,0.05,0.005] --scheduler tcp://cluster:8786 --out sweeps/big
    kite sweep --scenario thesis-6.4c --cases cases.yaml --out sweeps/list --resume

Writes DIR/sweep.csv (one row per run), DIR/runs.jsonl (the journal --resume reads), DIR/power_curve.png,
DIR/safety.png, DIR/cycle_time.png and DIR/sweep.json. docs/sweep.md says how to read them.
"""
from __future__ import annotations

import argparse
import sys

from kite_common.yamlfile import ConfigError


def add_engine_arguments(parser: argparse.ArgumentParser) -> None:
    """--workers / --scheduler / --no-progress, shared with kite tune."""
    parser.add_argument('--workers', type=int, default=None, metavar='N',
                        help="local Dask cluster of N worker processes (default: the machine's cores)")
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='run on an existing Dask scheduler instead, e.g. tcp://HOST:8786')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')


def add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--scenario', help='scenario name or YAML path (or `scenario:` in the cases file)')
    parser.add_argument('--grid', action='append', default=[], metavar='KEY=VALUES',
                        help='an axis: KEY=a:b:step (inclusive) or KEY=v1,v2,... (repeatable: the product)')
    parser.add_argument('--cases', metavar='FILE.yaml', help='a list of cases, each a mapping of KEY: value')
    parser.add_argument('--set', action='append', default=[], metavar='KEY=VALUE', dest='overrides',
                        help='an override for every run (repeatable), as kite sim --set')
    parser.add_argument('--duration', type=float, default=None, metavar='S',
                        help="simulated seconds per run (default: the scenario's duration_s)")
    parser.add_argument('--skip-cycles', type=int, default=None, metavar='N',
                        help='warm-up cycles left out of the means (default 1)')
    parser.add_argument('--out', required=True, metavar='DIR', help='output folder')
    parser.add_argument('--resume', action='store_true', help="run only the rows DIR's journal does not hold")
    parser.add_argument('--fresh', action='store_true', help='discard a sweep already in DIR')
    parser.add_argument('--no-plots', action='store_true', help='the table only')
    add_engine_arguments(parser)


def cases_from_args(args: argparse.Namespace):
    from kite_tools.sweep.cases import build_cases, load_cases_file
    head, listed = load_cases_file(args.cases) if args.cases else ({}, None)
    scenario = args.scenario or head.get('scenario')
    if not scenario:
        raise ValueError('give --scenario (or `scenario:` in the cases file)')
    if not args.grid and not listed:
        raise ValueError('nothing to sweep: give --grid KEY=VALUES and/or --cases FILE')
    skip = args.skip_cycles if args.skip_cycles is not None else int(head.get('skip_cycles', 1))
    duration = args.duration if args.duration is not None else head.get('duration_s')
    fixed = [str(s) for s in head.get('set', [])] + list(args.overrides)
    return build_cases(scenario, args.grid, fixed, listed, None if duration is None else float(duration), skip)


def run_sweep(args: argparse.Namespace) -> int:
    from kite_tools.sweep.core import SweepError
    from kite_tools.sweep.core import run_sweep as sweep
    try:
        cases = cases_from_args(args)
        out = sweep(cases, args.out, args.workers, args.scheduler, resume=args.resume, fresh=args.fresh,
                    progress=not args.no_progress, figures=not args.no_plots)
    except (ConfigError, ValueError, SweepError, OSError) as exc:
        print(f'kite sweep: {exc}', file=sys.stderr)
        return 2
    print(f'kite sweep: {out.line()}', file=sys.stderr)
    for path in out.figures:
        print(f'kite sweep: figure {path}', file=sys.stderr)
    return 130 if out.interrupted else 0
