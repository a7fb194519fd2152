"""Fill any ROS message or service part with deterministic pseudo-random values, field by field.

Used by the round-trip test on both sides of the DDS link: the same seed gives the same message.
"""
from __future__ import annotations

import importlib
import os
import random
import re
import zlib

from ament_index_python.packages import get_package_share_directory

INT_BITS = {'int8': 8, 'int16': 16, 'int32': 32, 'int64': 64, 'uint8': 8, 'uint16': 16, 'uint32': 32,
            'uint64': 64, 'octet': 8, 'byte': 8, 'char': 8}


def interface_names(package: str = 'kite_interfaces'):
    """(msg names, srv names) declared by the package, from its installed share folder."""
    share = get_package_share_directory(package)
    names = {}
    for kind in ('msg', 'srv'):
        folder = os.path.join(share, kind)
        names[kind] = sorted(f[:-4] for f in os.listdir(folder) if f.endswith('.' + kind))
    return names['msg'], names['srv']


def load(package: str, kind: str, name: str):
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _value(rng: random.Random, ftype: str):
    m = re.fullmatch(r'sequence<(.+?)(?:, (\d+))?>', ftype)
    if m:
        return [_value(rng, m.group(1)) for _ in range(rng.randint(0, min(3, int(m.group(2) or 3))))]
    m = re.fullmatch(r'(.+)\[(\d+)\]', ftype)
    if m:
        return [_value(rng, m.group(1)) for _ in range(int(m.group(2)))]
    if ftype == 'boolean':
        return rng.random() < 0.5
    if ftype in ('float', 'double'):
        return float(rng.randint(-10**6, 10**6)) / 64.0 if ftype == 'float' else rng.uniform(-1e6, 1e6)
    if ftype in INT_BITS:
        bits = INT_BITS[ftype]
        if ftype.startswith('int'):
            return rng.randint(-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
        v = rng.randint(0, 2 ** bits - 1)
        return bytes([v]) if ftype == 'octet' or ftype == 'byte' else v
    if ftype.startswith('string') or ftype.startswith('wstring'):
        return ''.join(rng.choice('abcXYZ 0123_-/') for _ in range(rng.randint(0, 12)))
    if '/' in ftype:
        pkg, name = ftype.split('/')
        return fill(load(pkg, 'msg', name)(), rng)
    raise ValueError(f'no filler for field type {ftype}')


def fill(msg, rng: random.Random):
    for field, ftype in msg.get_fields_and_field_types().items():
        value = _value(rng, ftype)
        if ftype == 'char':
            value = value % 128
        setattr(msg, field, value)
    return msg


def seeded(msg_cls, seed_bytes: bytes):
    return fill(msg_cls(), random.Random(zlib.crc32(seed_bytes)))
