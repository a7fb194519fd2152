"""`kite run PACKAGE EXECUTABLE [args]` and `kite nodes`: what `ros2 run` does, for wheel-only machines."""
from __future__ import annotations

import os
import sys

from kite_tools.bringup.executables import find_executable, list_executables


def add_run_arguments(parser) -> None:
    parser.add_argument('package')
    parser.add_argument('executable')
    parser.add_argument('node_args', nargs='...', help='passed on, e.g. --ros-args -p backend:=sim')


def run_run(args) -> int:
    try:
        path = find_executable(args.package, args.executable)
    except LookupError as exc:
        print(f'kite run: {exc}', file=sys.stderr)
        return 2
    os.execv(path, [path, *args.node_args])
    return 0  # not reached


def add_nodes_arguments(parser) -> None:
    pass


def run_nodes(args) -> int:
    for package, executable, path in list_executables():
        print(f'{package:20s} {executable:16s} {path}')
    return 0
