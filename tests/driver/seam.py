"""Test helpers: a stand-in for the sim's hardware seam, and a command publisher process."""
from __future__ import annotations

import os
import random
import sys
import threading

from kite_interfaces.msg import HwAnalog, HwEncoder, WinchCommand
from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage

CMD_PUBLISHER = os.path.join(os.path.dirname(__file__), 'cmd_publisher.py')


class FakeSeam:
    """Publishes /hw/encoder and /hw/analog at 125 Hz from a Watcher's node, like kite_sim would."""

    def __init__(self, watcher, period_s: float = 0.008, noise_a: float = 0.1):
        self.node = watcher.node
        self.enc_pub = self.node.create_publisher(HwEncoder, '/hw/encoder', 50)
        self.analog_pub = self.node.create_publisher(HwAnalog, '/hw/analog', 50)
        self.lock = threading.Lock()
        self.main_a, self.storage_a, self.battery_v = 0.0, 0.0, 24.0
        self.main_ratio = None           # override the raw ratio (out-of-range tests)
        self.encoder_on, self.analog_on = True, True
        self.position, self.t = 0, 0.0
        self.noise_a = noise_a           # a working 1122 is noisy (a frozen reading is a stuck sensor)
        self.rng = random.Random(3)
        self.timer = self.node.create_timer(period_s, self._tick)

    def set(self, **kw):
        with self.lock:
            for k, v in kw.items():
                setattr(self, k, v)

    def _tick(self):
        with self.lock:
            self.t += 0.008
            stamp = self.node.get_clock().now().to_msg()     # when read, as the sim stamps its seam messages
            if self.encoder_on:
                self.position += 20
                msg = HwEncoder(position=self.position, position_change=20, time_change_ms=8.0, event_time_s=self.t)
                msg.header.stamp = stamp
                self.enc_pub.publish(msg)
            if self.analog_on:
                main_a, storage_a = (x + self.rng.gauss(0.0, self.noise_a) for x in (self.main_a, self.storage_a))
                ratio = self.main_ratio if self.main_ratio is not None else ratio_from_1122_current(main_a)
                msg = HwAnalog(main_current_ratio=ratio, storage_current_ratio=ratio_from_1122_current(storage_a),
                               battery_sensor_v=sensor_v_from_1135_voltage(self.battery_v))
                msg.header.stamp = stamp
                self.analog_pub.publish(msg)


class InProcessCommander:
    """WinchCommand at 50 Hz from the Watcher's node (for tests that do not kill the publisher)."""

    def __init__(self, watcher, main_v=6.0, storage_v=0.0, arm=True, period_s=0.02):
        self.node = watcher.node
        self.pub = self.node.create_publisher(WinchCommand, '/winch/command', 10)
        self.main_v, self.storage_v, self.arm, self.on = main_v, storage_v, arm, True
        self.seq = 0
        self.timer = self.node.create_timer(period_s, self._tick)

    def _tick(self):
        if not self.on:
            return
        self.seq += 1
        msg = WinchCommand(main_voltage_v=self.main_v, storage_voltage_v=self.storage_v, sequence=self.seq,
                           arm=self.arm)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)


def command_publisher_cmd(main_v: float = 6.0, storage_v: float = 0.0):
    return [sys.executable, CMD_PUBLISHER, str(main_v), str(storage_v)]
