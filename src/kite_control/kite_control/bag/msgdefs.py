"""ros2msg schema text for a message type, byte for byte as rosbag2 writes it into MCAP schemas.

rosbag2_cpp's LocalMessageDefinitionSource (the recorder's message definition source): the type's
installed .msg file as it is, then for each type it uses -- in sorted order, depth first, each
once -- a newline, a line of 80 '=', a line 'MSG: <name>' and that type's .msg file. The name is
spelled as the field spells it: 'std_msgs/Header' for a field `std_msgs/Header header`, and
'<package>/<Type>' for a field of a type of the same package written without one. Foxglove's
parser (@foxglove/rosmsg, ros2 mode) resolves a field type by exactly that name, so
'MSG: std_msgs/msg/Header' for a `std_msgs/Header` field leaves it undefined.

The .msg files come from the installed packages (ament index: share/<pkg>/msg/<Type>.msg).
"""
from __future__ import annotations

import os
import re
from functools import lru_cache
from typing import Callable, List, Optional, Tuple

from kite_control.bag.storage import BagError

SEPARATOR = '=' * 80
# rosbag2's PRIMITIVE_TYPES, plus wstring (rosbag2 would look for a package type 'wstring', fail,
# and fall back to IDL for the whole schema; no type this project records has one)
PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
                        'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'})
# rosbag2's MSG_FIELD_TYPE_REGEX: the first word of a line, with an optional [..] array suffix
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
MAX_DEPTH = 50  # rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


def _share_dir(package: str) -> str:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    try:
        return get_package_share_directory(package)
    except PackageNotFoundError:
        raise BagError(f"message package '{package}' is not installed (ament index)") from None


def split_type(type_name: str) -> Tuple[str, str]:
    """'pkg/msg/Type' or 'pkg/Type' -> ('pkg', 'Type')."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg' and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    raise BagError(f"'{type_name}' is not a message type name like pkg/msg/Type")


def installed_msg_text(package: str, name: str) -> str:
    path = os.path.join(_share_dir(package), 'msg', f'{name}.msg')
    try:
        with open(path, encoding='utf-8', newline='') as f:
            return f.read()
    except OSError:
        raise BagError(f'no message definition {package}/msg/{name} ({path})') from None


def field_types(text: str, package: str) -> List[str]:
    """The complex types a .msg text uses, named as rosbag2 names them (sorted, each once):
    'pkg/Type' as the field wrote it, '<package>/Type' for a type written without a package."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in PRIMITIVES:
            continue
        found.add(name if '/' in name else f'{package}/{name}')
    return sorted(found)


def full_definition(type_name: str, lookup: Optional[Callable[[str, str], str]] = None) -> str:
    """The full ros2msg text of type_name with every dependency, each once (depth-first, sorted)."""
    lookup = lookup or installed_msg_text
    seen = set()

    def text_of(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'{type_name}: message definitions nested deeper than {MAX_DEPTH} levels')
        package, typ = split_type(name)
        text = lookup(package, typ)
        parts = [text]
        for dep in field_types(text, package):
            if dep not in seen:
                seen.add(dep)
                parts.append(f'\n{SEPARATOR}\nMSG: {dep}\n')
                parts.append(text_of(dep, depth - 1))
        return ''.join(parts)

    return text_of(type_name, MAX_DEPTH)


@lru_cache(maxsize=256)
def cached_definition(type_name: str) -> str:
    return full_definition(type_name)
