"""Stamp <-> seconds conversions (builtin_interfaces only, no node)."""
import pytest

from kite_common.timeutil import s_to_stamp, stamp_to_s


@pytest.mark.parametrize('t,sec,nanosec', [(0.0, 0, 0), (1.5, 1, 500_000_000), (1001.9999999999999, 1002, 0),
                                           (2.000000001, 2, 1), (-0.25, -1, 750_000_000)])
def test_seconds_to_stamp_carries_into_the_seconds(t, sec, nanosec):
    st = s_to_stamp(t)
    assert (st.sec, st.nanosec) == (sec, nanosec)


def test_round_trip_within_a_nanosecond_for_run_times():
    for t in (0.123456789, 86399.999999999, 3600.5):
        assert abs(stamp_to_s(s_to_stamp(t)) - t) < 2e-9
