"""Helpers of test_interop.py: decode an MCAP file with Foxglove's npm libraries (interop/decode.mjs),
with rosbags and with mcap-ros2-support, and bring every decoded message to one plain form so that
the three can be compared value by value."""
from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import math
import os
import shutil
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

FOLDER = Path(__file__).parent / 'interop'
Decoded = Dict[str, List[Tuple[int, object]]]  # topic -> [(log time ns, the message as plain values)]


@contextmanager
def _npm_lock(exclusive: bool):
    """Test runs share this tree: one installs while nobody decodes, decoders run side by side."""
    key = hashlib.sha256(str(FOLDER).encode()).hexdigest()[:12]
    with open(os.path.join(tempfile.gettempdir(), f'kite-npm-{key}.lock'), 'w') as f:
        fcntl.flock(f, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield


def _stamp() -> Path:
    lock = (FOLDER / 'package-lock.json').read_bytes()
    return FOLDER / 'node_modules' / f'.kite-stamp-{hashlib.sha256(lock).hexdigest()[:16]}'


def ensure_npm_packages(timeout_s: float = 600.0) -> None:
    """`npm ci` into interop/node_modules from the committed package-lock.json, once per lock file
    (a stamp in node_modules), so a fresh clone needs only the npm registry."""
    for tool in ('node', 'npm'):
        if shutil.which(tool) is None:
            raise RuntimeError(f"'{tool}' not found on PATH: the bag interop test needs Node.js >= 18 and npm")
    with _npm_lock(exclusive=True):
        if _stamp().exists():
            return
        proc = subprocess.run(['npm', 'ci', '--no-audit', '--no-fund', '--loglevel=error'], cwd=FOLDER,
                              capture_output=True, text=True, timeout=timeout_s)
        if proc.returncode != 0:
            raise RuntimeError(f'npm ci in {FOLDER} failed (exit {proc.returncode}):\n{proc.stdout}{proc.stderr}')
        _stamp().touch()


def canon(value):
    """Decoded message (Foxglove JSON, rosbags dataclass, mcap_ros2 namespace) -> plain values."""
    if isinstance(value, dict):
        if set(value) == {'$bigint'}:
            return int(value['$bigint'])
        if set(value) == {'$float'}:
            return value['$float']
        return {k: canon(v) for k, v in value.items()}
    if isinstance(value, float):
        if math.isnan(value):
            return 'nan'
        return ('inf' if value > 0 else '-inf') if math.isinf(value) else value
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, np.ndarray):
        return [canon(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return canon(value.item())
    if isinstance(value, (list, tuple)):
        return [canon(v) for v in value]
    if dataclasses.is_dataclass(value):  # rosbags: fields are lower case; constants (upper) and __msgtype__ not
        return {f.name: canon(getattr(value, f.name)) for f in dataclasses.fields(value) if f.name[0].islower()}
    slots = getattr(type(value), '__slots__', None)
    if slots is not None:
        return {s: canon(getattr(value, s)) for s in slots}
    raise TypeError(f'cannot compare a {type(value).__name__}')


def _add(out: Decoded, topic: str, log_time_ns: int, msg) -> None:
    out.setdefault(topic, []).append((int(log_time_ns), canon(msg)))


def foxglove(paths: List[str], timeout_s: float = 300.0) -> Tuple[Decoded, dict]:
    """-> (messages by topic, the decoder's report: files, errors)."""
    with _npm_lock(exclusive=False):
        proc = subprocess.run(['node', str(FOLDER / 'decode.mjs'), *paths], cwd=FOLDER, capture_output=True,
                              text=True, timeout=timeout_s)
    if proc.returncode != 0:
        raise RuntimeError(f'decode.mjs failed (exit {proc.returncode}): {proc.stderr[-3000:]}')
    report = json.loads(proc.stdout)
    out: Decoded = {}
    for topic, log_time, msg in report.pop('messages'):
        _add(out, topic, int(log_time), msg)
    return out, report


def rosbags_decode(bag: str) -> Decoded:
    """rosbags' AnyReader on the bag folder, with nothing but the bag's own message definitions."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.msg import get_types_from_msg
    out: Decoded = {}
    with AnyReader([Path(bag)]) as reader:
        store = get_typestore(Stores.EMPTY)
        for c in reader.connections:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        for c, t, raw in reader.messages():
            _add(out, c.topic, t, store.deserialize_cdr(raw, c.msgtype))
    return out


def mcap_ros2_decode(path: str) -> Decoded:
    """mcap's reader with mcap-ros2-support's DecoderFactory (schemas parsed from the file)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out: Decoded = {}
    with open(path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            _add(out, channel.topic, message.log_time, decoded)
    return out


def differences(a: Decoded, b: Decoded, limit: int = 5) -> List[str]:
    """What differs between two decodings, per topic (messages compared in log-time order, by value:
    JSON from node has 0 where Python has 0.0)."""
    found = []
    for topic in sorted(set(a) | set(b)):
        xs = sorted(a.get(topic, []), key=lambda item: item[0])
        ys = sorted(b.get(topic, []), key=lambda item: item[0])
        if len(xs) != len(ys):
            found.append(f'{topic}: {len(xs)} messages vs {len(ys)}')
            continue
        found += [f'{topic} at {x[0]}: {json.dumps(x[1])[:300]} vs {json.dumps(y[1])[:300]}'
                  for x, y in zip(xs, ys, strict=True) if x != y][:limit]
    return found[:limit * 4]
