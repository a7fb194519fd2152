"""Glider and tether dynamics: quaternion norm, settling on a fixed tether, free fall, step convergence."""
import math

import pytest

from kite_sim.plant import QW, QZ, Plant
from kite_sim.scenario import load_scenario

G = 9.80665


def test_quaternion_norm_stays_unit_over_10_minutes():
    # gusty: white noise on N/E/D and gusts keep the attitude moving in all three axes
    plant = Plant(load_scenario('gusty'))
    plant.set_pulses(1500, 1500)
    worst, rolls = 0.0, []
    while plant.t < 600.0 - 1e-9:
        plant.step(0.1)
        q = plant.x[QW:QZ + 1]
        worst = max(worst, abs(math.sqrt(sum(c * c for c in q)) - 1.0))
        if round(plant.t * 10) % 10 == 0:
            rolls.append(plant.truth().roll_rad)
    assert worst < 1e-9
    assert max(rolls) - min(rolls) > math.radians(1.0)   # the attitude really moved
    assert not plant.events & 4                          # and it did not crash


@pytest.mark.parametrize('overrides', [
    ['glider.pitch_setpoint_deg=8'],                                     # default model (with cable drag)
    ['glider.pitch_setpoint_deg=5', 'tether.drag_coefficient=0'],        # the thesis's eq 3.29 (no cable drag)
])
def test_tethered_glider_settles_in_steady_22mps_at_constant_pitch(overrides):
    sc = load_scenario('baseline', ['sim.start=airborne', 'wind.speed_mps=22'] + overrides)
    plant = Plant(sc)
    plant.lock_winch()   # a fixed tether
    tension, elevation = [], []
    while plant.t < 120.0 - 1e-9:
        plant.step(0.1)
        if plant.t > 110.0:
            tr = plant.truth()
            tension.append(tr.tension_n)
            elevation.append(tr.elevation_rad)
    assert min(tension) > 10.0 and plant.events == 0
    assert (max(tension) - min(tension)) / max(tension) < 0.01
    assert (max(elevation) - min(elevation)) / max(elevation) < 0.01
    assert plant.truth().pitch_rad == pytest.approx(math.radians(sc.get('glider.pitch_setpoint_deg')), abs=0.004)


def test_without_aerodynamics_the_released_glider_falls_at_g():
    plant = Plant(load_scenario('baseline', ['sim.start=airborne']), aero=False)
    plant.release_cable()
    h0 = plant.truth().height_m
    plant.step(2.0)
    tr = plant.truth()
    assert h0 - tr.height_m == pytest.approx(0.5 * G * 2.0 ** 2, rel=1e-6)
    assert tr.ground_velocity_mps[2] == pytest.approx(G * 2.0, rel=1e-6)   # NED: down positive


def _run_60s(step_s=None):
    extra = [] if step_s is None else [f'sim.step_s={step_s}']
    sc = load_scenario('baseline', ['sim.start=airborne', 'glider.pitch_setpoint_deg=10'] + extra)
    plant = Plant(sc)
    plant.set_pulses(1620, 1560)   # paying out against the glider's pull, storage holding
    plant.step(60.0)
    tr, e = plant.truth(), plant.energies()
    return plant.step_s, {'length': tr.cable_length_m, 'height': tr.height_m, 'tension': tr.tension_n,
                          'mech_j': e['mech_in_j'], 'elec_j': e['elec_generated_j']}


def test_halving_the_step_changes_a_60s_result_by_less_than_0_1_percent():
    default_step, coarse = _run_60s()              # the scenario's default step
    _, fine = _run_60s(default_step / 2)
    assert coarse['length'] > 120.0 and coarse['mech_j'] > 1000.0   # it really paid out under load
    for key in coarse:
        assert coarse[key] == pytest.approx(fine[key], rel=1e-3), key


def test_spirit100_preset_is_scaled_labelled_and_flies_on_a_fixed_tether():
    sc = load_scenario('baseline', ['sim.start=airborne', 'glider.preset=spirit100', 'glider.pitch_setpoint_deg=6'])
    plant = Plant(sc)
    assert plant.glider.mass_kg == 2.08 and plant.glider.span_m == 2.52 and 'SCALED' in plant.glider.label
    plant.lock_winch()
    plant.step(40.0)
    t1 = plant.truth().tension_n
    plant.step(5.0)
    tr = plant.truth()
    assert tr.events == 0 and tr.tension_n == pytest.approx(t1, rel=0.01) and tr.height_m > 50.0
