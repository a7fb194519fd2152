"""`kite tune`: search ADAPTIVE's set-points per wind for the highest mean electrical power under constraints
(no crash, stall or slack; rms current within the motor's rating; tension within thesis Table 7.5), Optuna's
TPE with its trials on Dask; then a gain schedule and a report on gust seeds and winds the search never saw.

    kite tune --scenario thesis-6.4c --wind 22,25 --trials 150 --seeds 1,2 \\
        --set 'wind.noise_psd=[0.05,0.05,0.005]' --workers 2 --out tune/6.4c
    kite tune ... --out tune/6.4c --resume          (after an interrupt, or with a larger --trials)

Writes DIR/schedule.yaml (the controller's parameter file: set-points against wind), DIR/report.md,
DIR/validation.csv, DIR/validation.png, DIR/trials.csv and the study journal DIR/study.log.
"""
from __future__ import annotations

import argparse
import sys

from kite_common.yamlfile import ConfigError
from kite_tools.cli.sweep import add_engine_arguments


def _floats(text: str):
    return tuple(float(x) for x in text.split(',') if x.strip())


def _ints(text: str):
    return tuple(int(x) for x in text.split(',') if x.strip())


def add_tune_arguments(parser: argparse.ArgumentParser) -> None:
    a = parser.add_argument
    a('--scenario', required=True, help='scenario name or YAML path')
    a('--wind', type=_floats, required=True, metavar='W1,W2,...', help='winds to tune at, m/s')
    a('--trials', type=int, default=200, metavar='N', help='trials per wind (default 200)')
    a('--seeds', type=_ints, default=(1, 2), metavar='S1,...', help='training gust seeds, wind.seed (default 1,2)')
    a('--set', action='append', default=[], metavar='KEY=VALUE', dest='overrides',
      help="every run's overrides (repeatable), e.g. 'wind.noise_psd=[0.05,0.05,0.005]' for gusts")
    a('--duration', type=float, default=None, metavar='S', help="search runs' simulated seconds (default: scenario)")
    a('--skip-cycles', type=int, default=1, metavar='N', help='warm-up cycles left out of the means (default 1)')
    a('--knobs', default='', metavar='NAME,...', help='search only these set-points (default: all of tune.space)')
    a('--limit', action='append', default=[], metavar='NAME=VALUE',
      help='constraint limits: rms_a (12.5), tension_max_n (150), low_tension_s (0)')
    a('--batch', type=int, default=8, metavar='N', help='trials asked per study per round (default 8)')
    a('--seed', type=int, default=0, help="the sampler's seed (default 0)")
    a('--select', type=int, default=4, metavar='K', help='best trials per wind re-run on the selection seeds')
    a('--select-seeds', type=_ints, default=(11, 12, 13), metavar='S1,...')
    a('--validate-winds', type=_floats, default=(), metavar='W1,...',
      help='validation winds (default: the tuned winds and the midpoints between them)')
    a('--validate-seeds', type=_ints, default=(101, 102, 103, 104, 105), metavar='S1,...')
    a('--validate-duration', type=float, default=600.0, metavar='S')
    a('--out', required=True, metavar='DIR')
    a('--resume', action='store_true', help='continue the tune in DIR')
    add_engine_arguments(parser)


def spec_from_args(args: argparse.Namespace):
    from kite_tools.sweep.cases import scenario_sha256
    from kite_tools.tune import space
    from kite_tools.tune.objective import Limits
    from kite_tools.tune.study import TuneSpec
    knobs = tuple(space.knobs([n for n in args.knobs.split(',') if n]))
    space.check_space(knobs)
    if not args.wind or not args.seeds or args.trials < 1 or args.batch < 1:
        raise ValueError('need --wind, --seeds, --trials >= 1 and --batch >= 1')
    overlap = set(args.seeds) & (set(args.validate_seeds) | set(args.select_seeds))
    if overlap:
        raise ValueError(f'seeds {sorted(overlap)} are both trained on and used for selection/validation')
    return TuneSpec(args.scenario, scenario_sha256(args.scenario), tuple(sorted(args.wind)), args.seeds,
                    tuple(args.overrides), args.duration, args.skip_cycles, args.trials, args.batch, args.seed, knobs,
                    Limits.parse(args.limit))


def run_tune(args: argparse.Namespace) -> int:
    from kite_tools.tune.core import Stages, TuneError
    from kite_tools.tune.core import run_tune as tune
    try:
        spec = spec_from_args(args)
        stages = Stages(args.select, args.select_seeds, args.validate_winds, args.validate_seeds,
                        args.validate_duration)
        out = tune(spec, args.out, stages, args.workers, args.scheduler, args.resume, not args.no_progress)
    except KeyboardInterrupt:
        print(f'kite tune: interrupted; `--resume` continues the tune in {args.out}', file=sys.stderr)
        return 130
    except (ConfigError, ValueError, TuneError, OSError) as exc:
        print(f'kite tune: {exc}', file=sys.stderr)
        return 2
    for v in out['verdict']:
        print(f"kite tune: {v['wind_mps']:g} m/s: tuned {v['tuned_w']:.1f} W, ADAPTIVE {v['adaptive_w']:.1f} W, "
              f"{'clean' if v['clean'] else 'NOT clean'}: {'beats' if v['beats'] else 'does not beat'} ADAPTIVE",
              file=sys.stderr)
    print(f"kite tune: schedule {out['schedule']}, report {out['report']}", file=sys.stderr)
    return 0
