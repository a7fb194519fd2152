"""QoS bookkeeping for recording and replay (plain Python; the nodes convert to rclpy QoSProfile).

Like rosbag2: the recorder subscribes reliable only if every publisher offers reliable (a reliable
subscription does not match a best-effort publisher), transient-local only if every publisher is;
replay offers the first recorded publisher's profile.
"""
from __future__ import annotations

from typing import List

from kite_common.yamlfile import ConfigError, safe_load_text


def adapted_subscription(offered: List[dict]) -> dict:
    """The subscription profile that matches all offered publisher profiles."""
    reliable = bool(offered) and all(p.get('reliability') == 'reliable' for p in offered)
    latched = bool(offered) and all(p.get('durability') == 'transient_local' for p in offered)
    return {'reliability': 'reliable' if reliable else 'best_effort',
            'durability': 'transient_local' if latched else 'volatile'}


def parse_offered(text: str) -> List[dict]:
    """offered_qos_profiles YAML (rosbag2 v8 integers or v9 names) -> list of dicts with names."""
    try:  # the bag's own text: bounded like every YAML we read (no alias bombs)
        items = safe_load_text(text, 'offered_qos_profiles') if text else []
    except ConfigError:
        return []
    names = {'reliability': {1: 'reliable', 2: 'best_effort'}, 'durability': {1: 'transient_local', 2: 'volatile'},
             'history': {1: 'keep_last', 2: 'keep_all'}}
    out = []
    for item in items if isinstance(items, list) else []:
        if not isinstance(item, dict):
            continue
        p = dict(item)
        for key, table in names.items():
            if isinstance(p.get(key), int):
                p[key] = table.get(p[key], 'system_default')
        out.append(p)
    return out


def topic_list(text: str) -> List[str]:
    """'/a, /b /c' -> ['/a', '/b', '/c'] (the recorder's `topics` parameter; empty: all topics)."""
    return [t for t in text.replace(',', ' ').split() if t]
