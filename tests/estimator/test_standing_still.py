"""A winch standing still before launch (no encoder events, keep-alive sensor messages) is a valid
estimate of zero speed: the HighSpeed Encoder reports every change, so silence is information."""
import math

import pytest

from kite_control.estimation import make_estimator
from kite_control.estimation.base import SensorSample


def _still(i: int, count: int = 1234) -> SensorSample:
    return SensorSample(t_s=50.0 + 0.1 * i, encoder_count=count, encoder_event_time_s=3.0, main_current_a=0.0,
                        storage_current_a=0.0, battery_voltage_v=25.0, main_applied_voltage_v=0.0,
                        storage_applied_voltage_v=0.0)


@pytest.mark.parametrize('kind', ['lag', 'kalman'])
def test_standing_still_becomes_valid_at_zero_speed(kind):
    est = make_estimator(kind)
    out = [est.update(_still(i)) for i in range(20)]
    assert not out[0].valid or kind == 'lag'
    assert all(o.valid for o in out[5:]), [o.valid for o in out]
    assert all(abs(o.cable_speed_mps) < 1e-3 for o in out[5:])


def test_kalman_moving_again_after_standing_still_tracks_the_events():
    est = make_estimator('kalman')
    for i in range(20):
        est.update(_still(i))
    # then events at 125 Hz, 40 counts each (about 1.2 m/s of cable at gear 3.43, radius 0.021 m)
    t0, count = 52.0, 1234
    for j in range(1, 200):
        count += 40
        s = SensorSample(t_s=t0 + 0.008 * j, encoder_count=count, encoder_event_time_s=5.0 + 0.008 * j,
                         main_current_a=-5.0, storage_current_a=0.0, battery_voltage_v=25.0,
                         main_applied_voltage_v=0.0, storage_applied_voltage_v=0.0)
        out = est.update(s)
    expected_mps = 40 / 0.008 * (2 * math.pi / 4096) / est.model.k   # counts/s -> rad/s -> m/s (eq 3.23)
    assert out.valid
    assert out.cable_speed_mps == pytest.approx(expected_mps, rel=0.02)
