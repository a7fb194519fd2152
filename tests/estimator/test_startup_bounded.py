"""Issue 22 item 6, without DDS: 20 start-ups of the Kalman estimator on a winch that is already turning.

The simulator core and the driver's conversions (kite_tools.batch, what `kite sim` composes) run the
gusty scenario (airborne start, AUTO, the Kalman estimator: what `kite up --mode auto` runs); at 20
instants a fresh Kalman estimator starts on that stream, as the estimator node does when it starts
after the driver, some of them on a keep-alive repeat of an old event. None may publish a `valid`
state with |T*v| above mech_power_bound_w, each converges (valid within a second) and its energy
counter grows no faster than the bound allows.
"""
import random

import pytest

from kite_control.estimation import make_estimator
from kite_control.estimation.base import SensorSample
from kite_control.estimation.energy import MECH_POWER_BOUND_W

STARTS, WATCH_S = 20, 2.0


class LateStarts:
    """Stands in for the loop's estimator: feeds every sample to it and to estimators started later."""

    def __init__(self, est, starts, winch):
        self.est, self.name, self.winch = est, est.name, winch
        self.starts = sorted(starts)
        self.runs = []   # (start time, estimator, states)
        self.prev = None

    def update(self, s: SensorSample):
        while self.starts and s.t_s >= self.starts[0][0]:
            t0, stale = self.starts.pop(0)
            e = make_estimator('kalman', self.winch)
            states = []
            if stale and self.prev is not None:   # the first sample it sees: the driver's repeat of an old event
                states.append(e.update(SensorSample(**{**self.prev.__dict__, 't_s': s.t_s - 0.004})))
            self.runs.append((t0, e, states))
        for t0, e, states in self.runs:
            if s.t_s - t0 <= WATCH_S:
                states.append(e.update(s))
        self.prev = s
        return self.est.update(s)

    def reset(self):
        self.est.reset()


@pytest.fixture(scope='module')
def startups():
    from kite_sim.scenario import load_scenario
    from kite_tools import batch
    sc = load_scenario('gusty', [])
    rnd = random.Random(22)
    starts = [(rnd.uniform(0.2, 30.0), i % 3 == 0) for i in range(STARTS)]
    _kind, est = batch._estimator(sc)
    tap = LateStarts(est, starts, sc.winch_params())
    loop = batch._Loop(sc, batch.controller_settings(sc), tap, 'auto')
    while loop.plant.t < 30.0 + WATCH_S + 0.1:
        t, _truth, v_bat = loop.sense()
        loop.act(t, v_bat)
    assert len(tap.runs) == STARTS
    return tap.runs


def test_no_valid_state_beyond_the_power_bound_in_20_startups(startups):
    worst = max(abs(st.mech_power_w) for _t0, _e, states in startups for st in states if st.valid)
    assert worst <= MECH_POWER_BOUND_W, worst


def test_each_startup_converges_and_counts_only_bounded_energy(startups):
    for t0, e, states in startups:
        first = next((st.t_s for st in states if st.valid), None)
        assert first is not None and first - t0 < 1.0, (t0, first)
        assert not states[0].valid                            # never valid on its first sample
        span = states[-1].t_s - first
        assert abs(states[-1].mech_energy_j) <= MECH_POWER_BOUND_W * span, (t0, states[-1].mech_energy_j)
        assert e._convergence.converged
