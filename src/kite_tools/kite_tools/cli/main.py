"""`kite`: the field engineer's command. Each subcommand lives in its own module of this package."""
from __future__ import annotations

import argparse
import importlib
import sys

# subcommand -> module with add_arguments(parser) and run(args) -> int
SUBCOMMANDS = {
    'run': ('kite_tools.cli.run', 'run one node executable, as `ros2 run PACKAGE EXECUTABLE`'),
    'nodes': ('kite_tools.cli.run', 'list the node executables'),
    'up': ('kite_tools.cli.up', 'bring up the whole graph of a profile (sim or field)'),
    'sim': ('kite_tools.cli.sim', 'headless batch simulation of a scenario (sim, estimator, controller)'),
    'replay': ('kite_tools.cli.replay', 'publish a recorded bag again with its timing'),
    'report': ('kite_tools.cli.report', 'plots and summary of a recorded bag'),
    'identify': ('kite_tools.cli.identify', "the winch's parameters from a recorded test"),
    'calibrate': ('kite_tools.cli.calibrate', "the analog sensors' zeros and gains on the day, beside the profile"),
    'cable': ('kite_tools.cli.cable', "the cable-length reference: show it, set it (--set M) or confirm it"),
    'preflight': ('kite_tools.cli.preflight', 'the pre-flight checklist: PASS, WARN or FAIL; exit 0 if nothing fails'),
    'sweep': ('kite_tools.cli.sweep', 'many batch runs over axes of a scenario, on Dask: table and power curve'),
    'tune': ('kite_tools.cli.tune', 'search controller set-points per wind (Optuna on Dask): a gain schedule'),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='kite', description=(
        'Ground station of the tethered-glider winch: run nodes, bring up the graph, '
        'simulate headless, record, replay and report.'))
    sub = parser.add_subparsers(dest='command', metavar='COMMAND')
    for name, (module, help_text) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name != module:
                raise
            p.set_defaults(_module=None, _name=name)
            continue
        getattr(mod, f'add_{name}_arguments', getattr(mod, 'add_arguments', lambda _p: None))(p)
        p.set_defaults(_module=mod, _name=name)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 0
    if args._module is None:
        print(f'kite {args._name}: not built yet in this version', file=sys.stderr)
        return 2
    run = getattr(args._module, f'run_{args._name}', getattr(args._module, 'run', None))
    return int(run(args) or 0)


if __name__ == '__main__':
    sys.exit(main())
