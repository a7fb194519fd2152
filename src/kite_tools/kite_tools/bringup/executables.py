"""Where node executables live: <prefix>/lib/<package>/<executable>, as `ros2 run` finds them."""
from __future__ import annotations

import os
from typing import Iterator, Tuple

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

PACKAGES = ('kite_sim', 'kite_winch_driver', 'kite_control', 'kite_tools')


def find_executable(package: str, executable: str) -> str:
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        raise LookupError(f"package '{package}' not found (is env.sh sourced?)") from None
    path = os.path.join(prefix, 'lib', package, executable)
    if not os.access(path, os.X_OK):
        raise LookupError(f"no executable '{executable}' in package '{package}' ({path})")
    return path


def list_executables() -> Iterator[Tuple[str, str, str]]:
    for package in PACKAGES:
        try:
            folder = os.path.join(get_package_prefix(package), 'lib', package)
        except PackageNotFoundError:
            continue
        for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
            path = os.path.join(folder, name)
            if os.access(path, os.X_OK) and not os.path.isdir(path):
                yield package, name, path
