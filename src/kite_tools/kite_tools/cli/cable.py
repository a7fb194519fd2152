"""`kite cable`: the winch driver's cable-length reference from the command line (the console offers the same):
`kite cable` prints the length and whether it is verified, `--set M` sets the paid-out length at the present
encoder count (the winch still), `--confirm` keeps a length restored after a driver restart and clears its
unverified flag. Exit 1 when the driver refuses or does not answer."""
from __future__ import annotations

import sys

ORIGIN = 'kite cable'


def add_cable_arguments(parser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument('--set', type=float, metavar='M', dest='length_m', help='cable paid out now, m')
    group.add_argument('--confirm', action='store_true', help='confirm a length restored after a driver restart')


def run_cable(args) -> int:
    from kite_tools.cli.field_client import FieldClient
    client = FieldClient('kite_cable')
    try:
        if args.length_m is not None or args.confirm:
            r = client.set_cable_length(args.length_m or 0.0, args.confirm, ORIGIN)
            if r is None:
                print('kite cable: /winch_driver/set_cable_length did not answer (is the driver up?)', file=sys.stderr)
                return 1
            print(f'kite cable: {r.message}')
            if not r.success:
                return 1
        diag = client.fresh_diag(10.0)          # (a new process: discovery may take seconds on a loaded machine)
        if diag is None:
            print('kite cable: no /diagnostics from the winch driver', file=sys.stderr)
            return 1
        v = diag['values']
        unverified = v.get('cable_length_unverified') == 'True'
        print(f"kite cable: {v.get('cable_length_m', '?')} m paid out (count {v.get('cable_count', '?')}), "
              + ('UNVERIFIED: restored from ' + v.get('cable_length_restored_from', '?') if unverified else 'verified')
              + f"; {v.get('cable_length_store', '')}")
        return 0
    finally:
        client.close()
