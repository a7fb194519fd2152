"""Python message classes from type names ('pkg/msg/Type'), as rosidl_runtime_py.get_message does."""
from __future__ import annotations

import importlib

from kite_control.bag.storage import BagError


def message_class(type_name: str):
    parts = type_name.split('/')
    if len(parts) != 3:
        raise BagError(f"'{type_name}' is not a type name like pkg/msg/Type")
    try:
        return getattr(importlib.import_module(f'{parts[0]}.{parts[1]}'), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f"message type '{type_name}' is not installed here") from None
