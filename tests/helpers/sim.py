"""Test helpers for a running kite_sim node."""
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray

from kite_common.qos import STREAM
from kite_interfaces.msg import HwServo


def release_held_flight(watcher, timeout_s: float = 20.0, pulse_us: float = 1560.0) -> None:
    """An airborne start holds the flight until the first drive pulse (docs/sim.md `start_airborne`): send
    engaged frames a little off neutral at the 50 Hz frame rate until the sim reports `winch_held` False."""
    released = threading.Event()

    def on_diag(m):
        if any(kv.key == 'winch_held' and kv.value == 'False' for st in m.status for kv in st.values):
            released.set()
    sub = watcher.node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    pub = watcher.node.create_publisher(HwServo, '/hw/servo', STREAM)
    try:
        deadline = time.monotonic() + timeout_s
        while not released.wait(0.02):
            if time.monotonic() > deadline:
                raise AssertionError(f'the held flight was not released within {timeout_s} s')
            pub.publish(HwServo(main_pulse_us=pulse_us, storage_pulse_us=1500.0, engaged=True))
    finally:
        watcher.node.destroy_publisher(pub)
        watcher.node.destroy_subscription(sub)
