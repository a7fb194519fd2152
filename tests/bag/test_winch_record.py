"""The device clock for identification: receive stamps carry random delays (DDS, a loaded machine);
the lower envelope of stamp - device time recovers the clock offset to within the least delay, and
follows a slow drift (a simulator falling behind the wall clock)."""
import numpy as np

from kite_tools.analysis.winch_record import clock_offset


def test_lower_envelope_ignores_random_delays_and_follows_drift():
    rng = np.random.default_rng(1)
    device = np.arange(0.0, 60.0, 0.008)
    drift = 0.002 * device                      # 2 ms per second behind
    delay = 0.0005 + rng.exponential(0.015, device.size)  # 0.5 ms at least, 15 ms on average, heavy tail
    stamp = 1000.0 + device + drift + delay
    t, off = clock_offset(stamp, device)
    true_at = np.interp(t, stamp, 1000.0 + drift)
    err = off - true_at
    assert np.all(err > -0.005) and np.all(err < 0.005), err   # vs 15 ms mean delay: a few ms at most
    # the naive mean offset would be 15 ms late
    assert abs(np.mean(stamp - device - (1000.0 + drift)) - 0.0155) < 0.002


def test_no_events_is_a_clear_error():
    import pytest
    with pytest.raises(ValueError, match='never turned'):
        clock_offset(np.array([]), np.array([]))
