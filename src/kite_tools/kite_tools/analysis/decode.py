"""Decode recorded CDR messages with the bag's own ros2msg definitions (the rosbags library: plain
Python, no rclpy), and turn topics into numpy columns for report.py and identify.py."""
from __future__ import annotations

from typing import Dict, Iterable, List, Optional

import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from kite_control.bag.mcap_reader import BagReader
from kite_control.bag.storage import BagError


class Decoder:
    def __init__(self, bag: BagReader):
        self.store = get_typestore(Stores.EMPTY)
        types: Dict[str, object] = {}
        for f in bag.files:
            for name, text in f.schemas().items():
                try:
                    types.update(get_types_from_msg(text, name))
                except Exception as exc:  # a schema rosbags cannot parse: say which
                    raise BagError(f'{f.path}: schema of {name} does not parse: {exc}') from None
        self.store.register(types)

    def decode(self, type_name: str, data: bytes):
        return self.store.deserialize_cdr(data, type_name)


def _get(obj, path: str):
    for part in path.split('.'):
        obj = getattr(obj, part)
    return obj


def columns(bag: BagReader, topic: str, fields: Iterable[str],
            decoder: Optional[Decoder] = None) -> Dict[str, np.ndarray]:
    """{'t_ns': receive times, field: values...} for one topic."""
    decoder = decoder or Decoder(bag)
    fields = list(fields)
    rows: List[list] = []
    times: List[int] = []
    for m in bag.messages([topic]):
        msg = decoder.decode(m.type, m.data)
        rows.append([float(_get(msg, f)) for f in fields])
        times.append(m.log_time_ns)
    arr = np.array(rows, dtype=float).reshape(len(rows), len(fields))
    out = {'t_ns': np.array(times, dtype=np.int64)}
    out.update({f: arr[:, k] for k, f in enumerate(fields)})
    return out


def decoded(bag: BagReader, topic: str, decoder: Optional[Decoder] = None):
    """(log_time_ns, message) for every message of one topic."""
    decoder = decoder or Decoder(bag)
    for m in bag.messages([topic]):
        yield m.log_time_ns, decoder.decode(m.type, m.data)
