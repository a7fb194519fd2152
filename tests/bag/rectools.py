"""Helpers of the recorder tests (test_recorder.py, test_power_cut.py): a sequence-numbered publisher,
the recorder as a process, and the sequence numbers a bag holds."""
import time

from kite_common.qos import STREAM
from kite_control.bag.mcap_reader import open_bag
from kite_interfaces.msg import WinchCommand

from helpers.procs import start_node

CMD = 'kite_interfaces/msg/WinchCommand'


class Publisher:
    """Publishes WinchCommand with sequence numbers at ~rate_hz from the watcher's own thread."""

    def __init__(self, watcher, topic, rate_hz=200.0):
        self.pub = watcher.node.create_publisher(WinchCommand, topic, STREAM)
        self.sent = []  # (monotonic time, sequence)
        self.timer = watcher.node.create_timer(1.0 / rate_hz, self._tick)

    def _tick(self):
        seq = len(self.sent)
        self.pub.publish(WinchCommand(sequence=seq, main_voltage_v=seq * 1e-3))
        self.sent.append((time.monotonic(), seq))


def _level(status) -> int:
    return status.level[0] if isinstance(status.level, bytes) else int(status.level)


def _recorder(tmp_path, name, *extra):
    return start_node('kite_control', 'recorder', '-p', f'output_dir:={tmp_path}', '-p', f'bag_name:={name}', *extra)


def _seqs(path, topic='/winch/command'):
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.EMPTY)
    bag = open_bag(path)
    from rosbags.typesys.msg import get_types_from_msg
    for f in bag.files:
        for n, text in f.schemas().items():
            store.register(get_types_from_msg(text, n))
    return bag, [store.deserialize_cdr(m.data, m.type).sequence for m in bag.messages([topic])]
