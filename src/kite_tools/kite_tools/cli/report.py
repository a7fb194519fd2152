"""`kite report BAG --out DIR`: PNG plots like thesis Figures 10.24-10.32 with the controller's
modes shaded, and summary.md / summary.json (per-cycle energy, mean power, efficiency, faults)."""
from __future__ import annotations

import sys

from kite_control.bag.storage import BagError


def add_report_arguments(parser) -> None:
    parser.add_argument('bag', help='bag folder or .mcap file')
    parser.add_argument('--out', required=True, metavar='DIR', help='folder for the plots and the summary')


def run_report(args) -> int:
    from kite_control.bag.mcap_reader import open_bag
    from kite_tools.analysis.report import build_report
    try:
        summary = build_report(open_bag(args.bag), args.out)
    except (BagError, ValueError, OSError) as exc:
        print(f'kite report: {exc}', file=sys.stderr)
        return 2
    for p in summary['problems']:
        print(f'kite report: warning: {p}', file=sys.stderr)
    for m in summary['missing']:
        print(f'kite report: not in the bag: {m}', file=sys.stderr)
    print(f'kite report: {len(summary["figures"])} figures, {len(summary["cycles"])} cycles, '
          f'{len(summary["faults"])} faults -> {args.out}/summary.md')
    return 0
