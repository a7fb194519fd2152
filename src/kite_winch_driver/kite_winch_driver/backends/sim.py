"""The sim backend: the driver on the simulator's hardware seam topics instead of the Phidgets.

In: /hw/encoder (HwEncoder, one per encoder event) and /hw/analog (HwAnalog, the InterfaceKit's
raw readings); out: /hw/servo (HwServo) at every servo frame. The raw values go through the same
conversions and safety code as the Phidget readings; each carries the sim's header stamp (when it was
read), which the safety checks use instead of the arrival time (DDS delivery is late under load).
A silent seam is caught by the driver's sensor
timeout (FAULT_DEVICE_DETACHED).
"""
from __future__ import annotations

import time
from typing import Any, Mapping, Optional

from rclpy.duration import Duration

from kite_common.drain import drain
from kite_common.params import ParamSpec
from kite_common.qos import STREAM
from kite_interfaces.msg import HwAnalog, HwEncoder, HwServo
from kite_model.rc_pulse import NEUTRAL_US
from kite_winch_driver.backends.base import Backend, BackendError, SensorSink

POLL_LIMIT = 500   # the seam's queue depth (kite_common.qos.STREAM)


class SimBackend(Backend):
    name = 'sim'
    PARAMS = (
        ParamSpec('sim_encoder_topic', '/hw/encoder', 'sim backend: HwEncoder events in', read_only=True),
        ParamSpec('sim_analog_topic', '/hw/analog', 'sim backend: HwAnalog readings in', read_only=True),
        ParamSpec('sim_servo_topic', '/hw/servo', 'sim backend: HwServo pulses out', read_only=True),
    )

    def __init__(self):
        super().__init__()
        self._node = None
        self._subs = []
        self._pub = None
        self._engaged = False
        self._sink: Optional[SensorSink] = None
        self._topics = ''

    def configure(self, settings: Mapping[str, Any], sink: SensorSink, node: Optional[Any] = None) -> None:
        if node is None:
            raise BackendError('the sim backend needs the driver node to reach the hardware seam topics')
        self._node, self._sink = node, sink
        self._topics = ', '.join(settings[k] for k in ('sim_encoder_topic', 'sim_analog_topic', 'sim_servo_topic'))
        self._pub = node.create_publisher(HwServo, settings['sim_servo_topic'], STREAM)
        self._subs = [node.create_subscription(HwEncoder, settings['sim_encoder_topic'], self._on_encoder, STREAM),
                      node.create_subscription(HwAnalog, settings['sim_analog_topic'], self._on_analog, STREAM)]

    def poll(self) -> None:
        """The readings queued on our subscriptions, now: after a stall of the executor its timers run before its
        subscriptions, and a timeout judged then would call a seam silent whose readings are waiting here."""
        for sub in self._subs:
            for msg, _info in drain(sub, raw=False, limit=POLL_LIMIT):
                sub.callback(msg)

    def _reading_time(self, stamp) -> Optional[float]:
        """The sim's stamp (when it took the reading, ROS clock) on our monotonic clock; None if unstamped."""
        if stamp.sec == 0 and stamp.nanosec == 0:
            return None
        age_s = (self._node.get_clock().now().nanoseconds - (stamp.sec * 1_000_000_000 + stamp.nanosec)) * 1e-9
        return time.monotonic() - max(age_s, 0.0)

    def _on_encoder(self, msg: HwEncoder) -> None:
        self.snapshot.position, self.snapshot.event_time_s = msg.position, msg.event_time_s
        self._sink.on_encoder(msg.position, msg.position_change, msg.time_change_ms, msg.event_time_s,
                              self._reading_time(msg.header.stamp))

    def _on_analog(self, msg: HwAnalog) -> None:
        s = self.snapshot
        s.main_ratio, s.storage_ratio, s.battery_sensor_v = (msg.main_current_ratio, msg.storage_current_ratio,
                                                             msg.battery_sensor_v)
        self._sink.on_analog(msg.main_current_ratio, msg.storage_current_ratio, msg.battery_sensor_v,
                             self._reading_time(msg.header.stamp))

    def _publish(self, main_us: float, storage_us: float) -> None:
        if self._pub is None:
            return
        msg = HwServo(main_pulse_us=float(main_us), storage_pulse_us=float(storage_us), engaged=self._engaged)
        try:
            msg.header.stamp = self._node.get_clock().now().to_msg()
            self._pub.publish(msg)
        except Exception:  # context already shut down (SIGINT): the sim's pulse timeout stops the motors
            pass

    def report(self):
        return {'device.seam': f"simulator hardware seam: {self._topics}",
                'hardware_failsafe': "sim: the sim node's pulse timeout stands in for the Sabertooth's R/C timeout"}

    def activate(self) -> None:
        self._engaged = True
        self._publish(NEUTRAL_US, NEUTRAL_US)

    def write(self, main_pulse_us: float, storage_pulse_us: float) -> None:
        self._publish(main_pulse_us, storage_pulse_us)

    def go_safe(self) -> None:
        self._publish(NEUTRAL_US, NEUTRAL_US)

    def close(self) -> None:
        self._engaged = False
        self._publish(NEUTRAL_US, NEUTRAL_US)
        if self._pub is not None:
            try:  # let the last (disengaged) frame reach the sim before the publisher goes
                self._pub.wait_for_all_acked(Duration(seconds=0.5))
            except Exception:
                pass
        if self._node is not None:
            for sub in self._subs:
                self._node.destroy_subscription(sub)
            if self._pub is not None:
                self._node.destroy_publisher(self._pub)
        self._subs, self._pub, self._node = [], None, None
