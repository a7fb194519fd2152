"""ros2msg schema text for a message type: the type's .msg file followed by every type it uses,
each after a line of 80 '=' and 'MSG: pkg/msg/Type' (the text rosbag2 stores in MCAP schemas).

The .msg files come from the installed packages (ament index: share/<pkg>/msg/<Type>.msg).
"""
from __future__ import annotations

import os
import re
from functools import lru_cache
from typing import Callable, List, Optional, Tuple

from kite_control.bag.storage import BagError

SEPARATOR = '=' * 80
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
              'uint32', 'int64', 'uint64', 'string', 'wstring', 'time', 'duration'}


def _share_dir(package: str) -> str:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return get_package_share_directory(package)
    except PackageNotFoundError:
        raise BagError(f"message package '{package}' is not installed (ament index)") from None


def split_type(type_name: str) -> Tuple[str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type')."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise BagError(f"'{type_name}' is not a message type name like pkg/msg/Type")


def installed_msg_text(package: str, name: str) -> str:
    path = os.path.join(_share_dir(package), 'msg', f'{name}.msg')
    try:
        with open(path, encoding='utf-8') as f:
            return f.read()
    except OSError:
        raise BagError(f'no message definition {package}/msg/{name} ({path})') from None


def field_types(text: str, package: str) -> List[str]:
    """Complex types a .msg text uses, as 'pkg/msg/Type' in order of first use (constants skipped)."""
    found: List[str] = []
    for line in text.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) < 2 or '=' in tokens[1] or (len(tokens) > 2 and tokens[2].startswith('=')):
            continue  # blank, or a constant
        base = re.sub(r'<=\d+', '', tokens[0]).split('[')[0]
        if base in PRIMITIVES:
            continue
        if base == 'Header':
            base = 'std_msgs/Header'
        pkg, typ = split_type(base) if '/' in base else (package, base)
        full = f'{pkg}/msg/{typ}'
        if full not in found:
            found.append(full)
    return found


def full_definition(type_name: str, lookup: Optional[Callable[[str, str], str]] = None) -> str:
    """The full ros2msg text of type_name with every dependency, each once (depth-first order)."""
    lookup = lookup or installed_msg_text
    package, name = split_type(type_name)
    top = lookup(package, name)
    parts, seen = [top.rstrip('\n')], {f'{package}/msg/{name}'}
    stack = list(reversed(field_types(top, package)))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        dpkg, dname = split_type(dep)
        text = lookup(dpkg, dname)
        parts.append(f'{SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}')
        stack.extend(reversed([d for d in field_types(text, dpkg) if d not in seen]))
    return '\n'.join(parts) + '\n'


@lru_cache(maxsize=256)
def cached_definition(type_name: str) -> str:
    return full_definition(type_name)
