"""Read back what the recorder wrote: messages per topic and the /diagnostics texts, via kite's reader."""
from __future__ import annotations

from collections import Counter
from typing import List, Tuple

from kite_control.bag.mcap_reader import open_bag


def read_bag(path: str, recover_diag: bool = True) -> Tuple[Counter, List[Tuple[int, str]], bool]:
    """(messages per topic, [(log_time_ns, 'name: message key=value ...')] of /diagnostics, truncated)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    bag = open_bag(path)
    counts: Counter = Counter()
    diags: List[Tuple[int, str]] = []
    for m in bag.messages():
        counts[m.topic] += 1
        if recover_diag and m.topic == '/diagnostics':
            arr = deserialize_message(m.data, DiagnosticArray)
            for s in arr.status:
                diags.append((m.log_time_ns, f'{s.name}: {s.message} ' +
                              ' '.join(f'{kv.key}={kv.value}' for kv in s.values)))
    return counts, diags, bag.truncated


def diag_mentions(diags, name_part: str, text_part: str) -> bool:
    return any(name_part in d and text_part.lower() in d.lower() for _, d in diags)
