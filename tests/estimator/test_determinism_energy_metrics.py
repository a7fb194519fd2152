"""Bit-for-bit determinism of both estimators; the energy meter; the error metrics."""
import dataclasses
import math
import struct

import numpy as np
import pytest
from synth import simulate

from kite_control.estimation import make_estimator
from kite_control.estimation.energy import BoundedEnergy, EnergyMeter, elec_power_generated_w, mech_power_w
from kite_control.estimation.metrics import delay_s, estimation_errors


def _bits(outs):
    """Every float of every estimate as its exact 8 bytes."""
    return [tuple(struct.pack('<d', v) if isinstance(v, float) else v for v in dataclasses.astuple(o))
            for o in outs]


@pytest.mark.parametrize('kind', ['lag', 'kalman'])
def test_same_input_same_output_bit_for_bit(kind):
    r = simulate(4.0, lambda t: 12.0 if t < 2 else -15.0, lambda t: 60.0 + 30 * math.sin(3 * t), omega0=300.0)
    a, b = make_estimator(kind), make_estimator(kind)
    first = _bits([a.update(s) for s in r.samples])
    assert first == _bits([b.update(s) for s in r.samples])
    a.reset()
    assert first == _bits([a.update(s) for s in r.samples])  # reset gives a fresh filter
    other = make_estimator(kind)
    changed = [dataclasses.replace(s, main_current_a=s.main_current_a + 1e-9) for s in r.samples]
    assert first != _bits([other.update(s) for s in changed])  # the comparison can see a change


def test_energy_meter_integrates_and_ignores_repeated_times():
    m = EnergyMeter()
    for j in range(101):
        e_mech, e_elec = m.update(j * 0.01, 100.0, -50.0)
    assert e_mech == pytest.approx(100.0) and e_elec == pytest.approx(-50.0)
    assert m.update(1.0, 1e6, 1e6) == (e_mech, e_elec)
    assert m.update(0.5, 1e6, 1e6) == (e_mech, e_elec)


def test_power_sign_convention():
    # generating: paying out under tension, main current negative with positive applied voltage
    assert mech_power_w(150.0, 2.0) == 300.0
    assert elec_power_generated_w(12.0, -10.0) == 120.0
    assert elec_power_generated_w(-24.0, -10.0) == -240.0  # launch: driving in, costs energy


@pytest.mark.parametrize('kind', ['kalman', 'lag'])
def test_estimator_energies_match_the_powers_it_reports_while_valid(kind):
    r = simulate(3.0, lambda t: 12.0, lambda t: 100.0, omega0=400.0)
    est = make_estimator(kind)
    outs = [est.update(s) for s in r.samples]
    assert not outs[0].valid and outs[-1].valid
    first = next(i for i, o in enumerate(outs) if o.valid)
    assert all(o.valid for o in outs[first:]) and outs[first - 1].mech_energy_j == 0.0   # nothing before valid
    t = np.array([o.t_s for o in outs[first:]])
    p = np.array([o.mech_power_w for o in outs[first:]])
    q = np.array([o.elec_power_generated_w for o in outs[first:]])
    assert outs[-1].mech_energy_j == pytest.approx(np.trapezoid(p, t), rel=1e-9)
    assert outs[-1].elec_energy_generated_j == pytest.approx(np.trapezoid(q, t), rel=1e-9)
    assert outs[-1].mech_energy_j > 0


def test_energy_meter_skips_intervals_with_a_sample_that_does_not_count():
    m = EnergyMeter()
    m.update(0.0, 100.0, 10.0)
    assert m.update(1.0, 100.0, 10.0) == (100.0, 10.0)
    assert m.update(2.0, 1e6, 1e6, count=False) == (100.0, 10.0)     # a fault: neither interval at it counts
    assert m.update(3.0, 100.0, 10.0) == (100.0, 10.0)
    assert m.update(4.0, 100.0, 10.0) == (200.0, 20.0)


def test_a_power_beyond_the_bound_is_a_fault_of_the_estimate_not_energy():
    b = BoundedEnergy(mech_power_bound_w=3000.0)
    assert b.update(0.0, 100.0, 50.0, True) == (True, 0.0, 0.0)
    assert b.update(1.0, 1e6, 50.0, True) == (False, 0.0, 0.0)      # ~1 MW: not valid, not counted
    assert b.update(2.0, 100.0, 50.0, True) == (True, 0.0, 0.0)
    assert b.update(3.0, -3000.0, 50.0, True)[0] and b.power_faults == 1
    assert b.update(4.0, float('nan'), 0.0, True)[0] is False and b.power_faults == 2


@pytest.mark.parametrize('shift_s', [0.0, 0.0073, -0.021, 0.1234])
def test_delay_from_cross_correlation_has_sub_sample_resolution(shift_s):
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.004, 0.012, 5000))  # irregular, ~8 ms apart
    f = lambda t: np.sin(2 * np.pi * 0.3 * t) + 0.5 * np.sin(2 * np.pi * 1.7 * t + 1)  # noqa: E731
    assert delay_s(t, f(t), f(t - shift_s)) == pytest.approx(shift_s, abs=0.0005)


def test_estimation_errors_reports_rms_of_speed_and_tension():
    t = np.arange(0, 10, 0.008)
    true_v = np.sin(t)
    out = estimation_errors(t, true_v, true_v + 0.1, 100 + 0 * t, 100 + 3 * np.sign(np.sin(7 * t)))
    assert out['speed_rms_error_mps'] == pytest.approx(0.1)
    assert out['tension_rms_error_n'] == pytest.approx(3.0, rel=0.01)
    assert out['speed_delay_s'] == pytest.approx(0.0, abs=0.0005)
