"""The Kalman filter's parts on their own: the device clock, the drive torque between readings, the update."""
import pytest

from kite_control.estimation.kalman_constants import CLOCK_LEAK_S_PER_S, COUNT_INTERVAL_S
from kite_control.estimation.kalman_model import joseph_update
from kite_control.estimation.kalman_timing import DeviceClock, DriveTorque


def test_device_clock_follows_the_least_delayed_event_and_creeps_up_slowly():
    c = DeviceClock()
    c.start(10.010, 5.000)
    c.note(10.020, 5.015)   # less delayed than the first: the new offset
    assert c.offset == pytest.approx(5.005)
    c.note(11.020, 6.000)   # more delayed: the offset only creeps up
    assert c.offset == pytest.approx(5.005 + CLOCK_LEAK_S_PER_S * 1.0)
    assert c.device_time(11.020) == pytest.approx(11.020 - c.offset)


def test_drive_torque_interpolates_between_readings_and_holds_a_quiet_one():
    u = DriveTorque()
    u.note(1.000, 2.0)
    assert u.at(0.5) == 2.0 and u.at(2.0) == 2.0
    u.note(1.010, 4.0)
    assert u.at(1.005) == pytest.approx(3.0) and u.mean(1.000, 1.010) == pytest.approx(3.0)
    u.note(2.000, 6.0)   # a second without a change: held, then one encoder interval to change
    assert u.at(1.5) == 4.0 and u.at(2.0 - COUNT_INTERVAL_S / 2) == pytest.approx(5.0)


def test_joseph_update_gates_and_keeps_the_covariance_symmetric():
    x, p = [0.0, 0.0, 0.0], [[1.0, 0.2, 0.1], [0.2, 2.0, 0.3], [0.1, 0.3, 3.0]]
    h = [1.0, 0.0, 0.0]
    assert joseph_update(x, p, 10.0, h, 0.0, 0.01, gate2=36.0) is None   # 10 sigma off
    x2, p2 = joseph_update(x, p, 10.0, h, 0.0, 0.01, gate2=None)
    assert x2[0] == pytest.approx(10.0 / 1.01)
    assert all(p2[i][j] == p2[j][i] for i in range(3) for j in range(3)) and p2[0][0] < p[0][0]
