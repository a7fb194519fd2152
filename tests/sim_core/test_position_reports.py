"""The sim's position reports: a driver that matched after the first encoder event still learns where a still drum
is; a driven drum that stands still stays silent (the driver's stale-encoder trip needs that)."""
from kite_sim.position_reports import PositionReports


def reports(r, times, held=False, driven=False, events_at=()):
    out = []
    for t in times:
        if t in events_at:
            r.events_published(t)
        if r.due(t, held, driven):
            out.append(t)
    return out


def steps(t0, t1, dt=0.01):
    return [round(t0 + i * dt, 3) for i in range(int(round((t1 - t0) / dt)))]


def test_a_still_undriven_drum_reports_at_10_hz_even_after_events():
    r = PositionReports()
    # events for the first 0.5 s (published before anyone listened), then the drum stands still
    got = reports(r, steps(0.0, 2.0), events_at=set(steps(0.0, 0.5)))
    assert got and min(got) >= 0.59 and len(got) == 14     # 0.6 .. 1.9 s, every 0.1 s
    assert all(b - a >= 0.1 - 1e-9 for a, b in zip(got, got[1:], strict=False))


def test_no_reports_while_events_flow():
    r = PositionReports()
    assert reports(r, steps(0.0, 2.0), events_at=set(steps(0.0, 2.0))) == []


def test_a_driven_still_drum_is_silent_and_a_held_one_reports():
    assert reports(PositionReports(), steps(0.0, 2.0), driven=True) == []
    held = reports(PositionReports(), steps(0.0, 1.0), held=True)
    assert len(held) == 10


def test_reset_starts_over():
    r = PositionReports()
    reports(r, steps(0.0, 1.0), events_at=set(steps(0.0, 1.0)))
    r.reset()
    assert r.due(1.0, False, False)
