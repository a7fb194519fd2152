"""The real-time step accounting of the sim node (plain Python)."""
import pytest

from kite_sim.nodes.step_schedule import StepSchedule

MS = 1_000_000


def test_on_time_late_and_skipped_periods_are_counted():
    s = StepSchedule(0.01, late_threshold_s=0.005)
    assert s.record(-160 * MS, -5 * MS).periods == 1        # the first call only starts the schedule, on the
    assert s.calls == 0                                     # timer's grid (periods it skipped meanwhile are
    assert s.record(0, 1 * MS).periods == 1                 # not misses); then on time (1 ms late)
    v = s.record(10 * MS, 17 * MS)                          # 7 ms late: late
    assert (v.periods, v.on_schedule) == (1, False) and v.lateness_s == pytest.approx(0.007)
    v = s.record(40 * MS, 41 * MS)                          # the timer skipped 20 and 30 ms
    assert v.periods == 3 and v.on_schedule
    assert (s.calls, s.on_schedule, s.late, s.missed, s.scheduled) == (3, 2, 1, 2, 5)
    assert s.on_schedule_fraction == pytest.approx(2 / 5)


def test_percentiles_come_from_the_whole_run():
    s = StepSchedule(0.01, late_threshold_s=0.005)
    s.record(-10 * MS, -10 * MS)
    for i in range(1000):
        s.record(i * 10 * MS, i * 10 * MS + (200_000 if i % 100 else 30 * MS))  # 0.2 ms, 1 % at 30 ms
    assert s.percentile_s(50) == pytest.approx(0.25e-3)     # upper edge of the 0.2-0.25 ms bin
    assert s.percentile_s(99) == pytest.approx(0.25e-3)
    assert s.percentile_s(99.95) == pytest.approx(30.05e-3)
    summary = s.summary()
    assert summary['steps_late'] == 10 and summary['lateness_max_ms'] == pytest.approx(30.0)
    assert summary['on_schedule_fraction'] == pytest.approx(0.99)


def test_early_calls_count_as_zero_lateness():
    s = StepSchedule(0.01, late_threshold_s=0.005)
    s.record(0, 0)
    assert s.record(10 * MS, 9 * MS).lateness_s == 0.0
