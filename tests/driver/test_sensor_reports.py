"""/winch/sensors follows every reading: each encoder event, and each analog reading with no report in the last 3/4
of the analog interval (the drum slow or still), so a command is never computed from a reading much older than the
8 ms data interval (issue 20: with the 10 Hz keep-alive alone, a controller at 50-100 Hz reused readings up to
100 ms old)."""
from core_rig import RecordingBackend
from test_phidget_backend import Clock  # noqa: E402 (tests/driver on the path)

from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_winch_driver.core import DriverCore
from kite_winch_driver.safety import SafetySettings

ZERO, BATTERY = ratio_from_1122_current(0.0), sensor_v_from_1135_voltage(24.0)


def rig():
    clock, reports = Clock(), []
    clock.t = 100.0
    core = DriverCore(RecordingBackend(), SafetySettings(), clock=clock,
                      on_sensors=lambda r, o: reports.append((clock.t, r.encoder_events, r.main_current_a)))
    return clock, core, reports


def test_an_encoder_event_and_the_analog_reading_of_its_interval_make_one_report():
    clock, core, reports = rig()
    for k in range(5):              # event, then the analog reading of the same interval
        clock.t += 0.008
        core.on_encoder(1000 + k, 1, 8.0, clock.t)
        core.on_analog(ZERO, ZERO, BATTERY)
    assert [e for _, e, _ in reports] == [1, 2, 3, 4, 5]


def test_a_silent_encoder_leaves_the_analog_readings_to_report():
    clock, core, reports = rig()
    clock.t += 0.008
    core.on_encoder(1000, 1, 8.0, clock.t)
    current = ratio_from_1122_current(3.0)
    for _ in range(4):              # the drum stops: analog readings only, each one reported with its current
        clock.t += 0.008
        core.on_analog(current, ZERO, BATTERY)
    clock.t += 0.008
    core.on_encoder(1001, 1, 32.0, clock.t)
    core.on_analog(ZERO, ZERO, BATTERY)     # came after the event: nothing new to say
    assert [e for _, e, _ in reports] == [1, 1, 1, 1, 1, 2]
    assert all(abs(i - 3.0) < 0.2 for _, _, i in reports[1:5])
    times = [t for t, _, _ in reports]
    assert max(b - a for a, b in zip(times[:-1], times[1:], strict=True)) < 0.0081


def _events_then_readings(event_after_s: float, reading_after_s: float, n: int = 4) -> int:
    """n intervals of an encoder event event_after_s into it and an analog reading reading_after_s after that."""
    clock, core, reports = rig()
    for k in range(n):
        clock.t += event_after_s
        core.on_encoder(1000 + k, 1, 8.0, clock.t)
        clock.t += reading_after_s
        core.on_analog(ZERO, ZERO, BATTERY)
    return len(reports)


def test_an_analog_reading_late_in_an_events_interval_is_reported_too():
    """The documented price of the rule: a reading 7 ms after the event (more than 3/4 of the interval) carries
    fresh currents and is sent; one 1 ms after it is not."""
    assert _events_then_readings(0.001, 0.007) == 8
    assert _events_then_readings(0.007, 0.001) == 5    # the device's first analog reading, then one per event
