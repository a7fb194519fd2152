"""Test helpers without rclpy: build messages and CDR bytes with rosbags from the installed .msg
definitions, and write bags through our writer."""
from __future__ import annotations

from typing import Iterable, Tuple

import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from kite_control.bag.mcap_writer import BagWriter, qos_profile_dict, qos_yaml
from kite_control.bag.msgdefs import full_definition
from kite_control.bag.storage import TopicInfo

_BASE_DEFAULTS = {'string': '', 'wstring': '', 'bool': False}


class Msgs:
    def __init__(self, *types: str):
        self.store = get_typestore(Stores.EMPTY)
        for t in types:
            self.store.register(get_types_from_msg(full_definition(t), t))

    def _default(self, node):
        kind, desc = node
        if kind == 1:  # base
            return _BASE_DEFAULTS.get(desc[0], 0)
        if kind == 2:
            return self.make(desc)
        inner, length = desc
        if kind == 3:  # fixed array
            if inner[0] == 1 and inner[1][0] not in ('string', 'wstring'):
                return np.zeros(length, dtype=np.float64 if 'float' in inner[1][0] else np.int64)
            return [self._default(inner) for _ in range(length)]
        if inner[0] == 1 and inner[1][0] not in ('string', 'wstring'):
            return np.zeros(0, dtype=np.float64 if 'float' in inner[1][0] else np.uint8)
        return []

    def make(self, type_name: str, **values):
        _consts, fields = self.store.fielddefs[type_name]
        kw = {name: values[name] if name in values else self._default(node) for name, node in fields}
        return self.store.types[type_name](**kw)

    def cdr(self, msg, type_name: str) -> bytes:
        return bytes(self.store.serialize_cdr(msg, type_name))

    def decode(self, data: bytes, type_name: str):
        return self.store.deserialize_cdr(data, type_name)


def write_bag(folder: str, msgs: Msgs, items: Iterable[Tuple[str, str, object, int]], **writer_options) -> BagWriter:
    """items: (topic, type, message, log_time_ns) in time order."""
    w = BagWriter(folder, **writer_options)
    q = qos_yaml([qos_profile_dict()])
    for topic, type_name, msg, t_ns in items:
        w.create_topic(TopicInfo(topic, type_name, 'cdr', q))
        w.write(topic, msgs.cdr(msg, type_name), t_ns)
    w.close()
    return w
