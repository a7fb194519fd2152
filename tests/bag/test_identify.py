"""identify.py recovers known winch parameters from synthetic step tests (and from the simulator's
test sequence when kite_sim.plant exists); test_sequence.py gives the Figure 9.3 steps."""
import importlib.util

import numpy as np
import pytest

from kite_tools.analysis import identification_sequence as test_sequence
from kite_tools.analysis import identify

TRUE = dict(r=0.177, ke=0.0491, kt=0.0443, b=0.00027, j=670e-6)  # K_t != K_e, as eq 9.4 vs 9.5
K = (48 / 14) / 0.021


def synthetic(tension_steps: bool, noise: float = 1.0, seed: int = 1, rate_hz: float = 125.0):
    """The Figure 9.3 sequence through the exact winch model (eq 9.1-9.2), sampled like the Phidgets."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, test_sequence.duration_s(), 1.0 / rate_hz)
    t = t + rng.uniform(0, 0.002, len(t)) * (np.arange(len(t)) > 0)  # irregular event times
    v = np.array([test_sequence.voltage_at(x) for x in t])
    step_index = np.searchsorted([s.start_s for s in test_sequence.steps()], t, side='right')
    tension = (step_index % 3) * 25.0 if tension_steps else np.zeros_like(t)
    load = tension / K
    w = identify.simulate_speed(t, v, load, TRUE['r'], TRUE['ke'], TRUE['kt'], TRUE['b'], TRUE['j'], 0.0)
    # current from the electrical equation with L (tau = L/R ~ 2 ms) at the sampled instants
    i = (v - TRUE['ke'] * w) / TRUE['r']
    rec = identify.WinchRecord(t, v, i + rng.normal(0, 0.08 * noise, len(t)), w + rng.normal(0, 0.5 * noise, len(t)),
                               tension + rng.normal(0, 0.5 * noise, len(t)) if tension_steps else None)
    return rec


def _close(value, truth, tol):
    return abs(value - truth) <= tol * abs(truth)


def test_recovers_all_five_with_a_tension_signal():
    got = identify.identify(synthetic(tension_steps=True), K)
    assert _close(got.resistance_ohm, TRUE['r'], 0.05), got
    assert _close(got.k_e_vs_per_rad, TRUE['ke'], 0.05), got
    assert _close(got.k_t_nm_per_a, TRUE['kt'], 0.05), got
    assert _close(got.friction_nms_per_rad, TRUE['b'], 0.05), got
    assert _close(got.inertia_kgm2, TRUE['j'], 0.15), got
    assert got.quality['steady_state_R_Ke']['r2'] > 0.99
    assert got.quality['output_error_J']['r2'] > 0.99
    assert not got.notes


def test_no_load_test_assumes_kt_equals_ke_and_says_so():
    rec = synthetic(tension_steps=False)
    got = identify.identify(rec, K)
    assert got.notes and 'K_t taken equal to K_e' in got.notes[0]
    assert got.k_t_nm_per_a == got.k_e_vs_per_rad
    # what the no-load test does determine: the ratios b/K_t and J/K_t of the true motor
    assert _close(got.friction_nms_per_rad / got.k_t_nm_per_a, TRUE['b'] / TRUE['kt'], 0.05)
    assert _close(got.inertia_kgm2 / got.k_t_nm_per_a, TRUE['j'] / TRUE['kt'], 0.15)


def test_wrong_inertia_is_visible_in_the_output_error():
    rec = synthetic(tension_steps=True, noise=0.0)
    load = rec.tension_n / K
    good = identify.simulate_speed(rec.t_s, rec.voltage_v, load, TRUE['r'], TRUE['ke'], TRUE['kt'], TRUE['b'],
                                   TRUE['j'], 0.0)
    bad = identify.simulate_speed(rec.t_s, rec.voltage_v, load, TRUE['r'], TRUE['ke'], TRUE['kt'], TRUE['b'],
                                  TRUE['j'] * 3, 0.0)
    assert np.max(np.abs(good - rec.speed_radps)) < 1e-6
    assert np.max(np.abs(bad - rec.speed_radps)) > 10.0


def test_too_little_data_is_refused():
    with pytest.raises(ValueError, match='too few'):
        identify.identify(identify.WinchRecord(*(np.zeros(5),) * 4), K)


def test_sequence_matches_figure_9_3_shape():
    s = test_sequence.steps()
    volts = [x.main_voltage_v for x in s]
    assert max(volts) == 24.0 and min(volts) == -24.0 and volts[0] == 0.0 and volts[-1] == 0.0
    assert all(b.start_s == a.end_s for a, b in zip(s, s[1:], strict=False))
    assert test_sequence.voltage_at(-1) == 0.0 and test_sequence.voltage_at(test_sequence.duration_s() + 1) == 0.0
    assert test_sequence.voltage_at(s[4].start_s + 0.1) == 24.0
    with pytest.raises(ValueError):
        test_sequence.steps([(1.0, 30.0)])


@pytest.mark.skipif(importlib.util.find_spec('kite_sim.plant') is None, reason='kite_sim.plant not built yet')
def test_identifies_the_simulated_winch():
    from kite_model.winch import THESIS_WINCH
    from kite_tools.analysis.sequence_in_sim import run_sequence_in_sim
    rec, k = run_sequence_in_sim('baseline')
    got = identify.identify(rec, k)
    m = THESIS_WINCH.main
    assert _close(got.resistance_ohm, m.resistance_ohm, 0.05), got
    assert _close(got.k_e_vs_per_rad, m.k_e_vs_per_rad, 0.05), got
    assert _close(got.k_t_nm_per_a, m.k_t_nm_per_a, 0.05), got
    assert _close(got.friction_nms_per_rad, m.friction_nms_per_rad, 0.05), got
    assert _close(got.inertia_kgm2, m.inertia_kgm2, 0.15), got
