"""A stalled executor is not a silent seam: before the driver judges its sensor timeout it takes the readings that
have arrived but whose callbacks have not run (the sim backend drains its subscriptions; rclpy runs a ready timer
before a ready subscription, so after a stall the frame would otherwise see only the reading before the stall)."""
from core_rig import RecordingBackend
from test_phidget_backend import Clock  # noqa: E402 (tests/driver on the path)

from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_winch_driver.core import DriverCore
from kite_winch_driver.safety import DEVICE_DETACHED, SafetySettings

ZERO, BATTERY = ratio_from_1122_current(0.0), sensor_v_from_1135_voltage(24.0)


class QueueBackend(RecordingBackend):
    """Readings that reached the process but wait for the executor: poll() hands them over."""

    def __init__(self, polls: bool):
        super().__init__()
        self.polls, self.queued = polls, []

    def poll(self):
        if self.polls:
            while self.queued:
                self.sink.on_analog(*self.queued.pop(0))


def stalled_then_framed(polls: bool) -> int:
    clock, backend = Clock(), QueueBackend(polls)
    clock.t = 100.0
    core = DriverCore(backend, SafetySettings(), clock=clock)
    backend.configure({}, core)
    core.activate()
    core.on_encoder(1000, 0, 0.0, 0.0, 100.0)
    for k in range(50):                           # 0.4 s of readings at 125 Hz, handled as they come
        clock.t = 100.0 + k * 0.008
        core.on_analog(ZERO, ZERO, BATTERY, clock.t)
    core.frame()
    # the executor stalls 0.9 s; the readings of that time arrive in the queue, stamped when they were taken
    backend.queued = [(ZERO, ZERO, BATTERY, 100.4 + k * 0.008) for k in range(112)]
    clock.t = 101.3
    core.frame()                                  # the frame timer runs first
    return core.safety.faults


def test_queued_readings_are_taken_before_the_sensor_timeout_is_judged():
    assert not stalled_then_framed(polls=True) & DEVICE_DETACHED


def test_without_them_the_same_stall_reads_as_a_silent_seam():
    # the control case: the trip the start-up graph test saw ("no analog sensor reading for 0.89 s")
    assert stalled_then_framed(polls=False) & DEVICE_DETACHED
