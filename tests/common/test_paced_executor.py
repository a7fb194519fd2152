"""PacedExecutor: a pause before each wait, so one wake-up takes what arrived meanwhile (the recorder)."""
import threading
import time

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import UInt32

from kite_common.drain import drain
from kite_common.paced_executor import PacedExecutor

pytestmark = pytest.mark.integration
PAUSE_S = 0.05


class Drainer(Node):
    def __init__(self, context, pause_s):
        super().__init__('paced_drainer', context=context)
        self.wake_pause_s = pause_s
        self.got, self.wakes = [], []
        self.sub = self.create_subscription(UInt32, '/paced/test', self.on_msg, 1000)

    def on_msg(self, msg):
        self.wakes.append(time.monotonic())
        self.got.append(msg.data)
        self.got += [m.data for m, _info in drain(self.sub, raw=False, limit=1000)]


def _run(pause_s, n=150):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, args=[])
    node = Drainer(ctx, pause_s)
    pub_node = Node('paced_pub', context=ctx)
    pub = pub_node.create_publisher(UInt32, '/paced/test', 1000)
    ex = PacedExecutor(context=ctx)
    ex.add_node(node)
    running = True

    def spin():
        while running:
            ex.spin_once(timeout_sec=0.02)
    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        deadline = time.monotonic() + 20
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert pub.get_subscription_count() == 1, 'the subscriber was not discovered in 20 s'
        for k in range(n):
            pub.publish(UInt32(data=k))
            time.sleep(0.002)
        deadline = time.monotonic() + 20
        while len(node.got) < n and time.monotonic() < deadline:
            time.sleep(0.01)
        return list(node.got), list(node.wakes)
    finally:
        running = False
        thread.join(2)
        ex.shutdown()
        node.destroy_node()
        pub_node.destroy_node()
        rclpy.shutdown(context=ctx)


def test_a_paced_node_takes_every_message_in_few_wake_ups_a_pause_apart():
    got, wakes = _run(PAUSE_S)
    assert got == list(range(150))
    gaps = [b - a for a, b in zip(wakes[:-1], wakes[1:], strict=True)]
    assert min(gaps) >= PAUSE_S * 0.98, f'two wake-ups {min(gaps) * 1e3:.1f} ms apart'
    assert len(wakes) < 150 / 3, f'{len(wakes)} wake-ups for 150 messages'


def test_no_pause_attribute_is_rclpys_executor():
    got, wakes = _run(0.0, n=50)
    assert got == list(range(50))
    assert wakes
