"""Events (ground, lift-off, slack, stall, crash, release), the Sabertooth model and injected faults."""
import math

import pytest

from kite_model.rc_pulse import duty_from_pulse
from kite_sim import events as ev
from kite_sim.aerodynamics import AEROSONDE
from kite_sim.plant import FAULTS, Plant
from kite_sim.scenario import load_scenario

G = 9.80665


def _plant(*overrides, pulses=(1500, 1500)):
    p = Plant(load_scenario('baseline', list(overrides)))
    p.set_pulses(*pulses)
    return p


def _onsets(plant, bit):
    return [t for t, b, on in plant.log.history if b == bit and on]


def test_on_the_ground_until_lift_exceeds_weight():
    plant = _plant()
    plant.set_pitch_setpoint(0.0)   # nose level: CL0 only, not enough at 22 m/s
    plant.step(5.0)
    tr = plant.truth()
    assert tr.events & ev.EVENT_ON_GROUND and abs(tr.height_m) < 1e-9 and not tr.launched
    assert tr.lift_n < AEROSONDE.mass_kg * G
    plant.set_pitch_setpoint(math.radians(15))
    plant.step(5.0)
    tr = plant.truth()
    assert not tr.events & ev.EVENT_ON_GROUND and tr.launched and tr.height_m > 5.0
    assert len(_onsets(plant, ev.EVENT_ON_GROUND)) == 1


def test_calm_wind_glider_never_lifts_off():
    plant = _plant('wind.speed_mps=5')
    plant.set_pitch_setpoint(math.radians(15))
    plant.step(10.0)
    assert plant.events & ev.EVENT_ON_GROUND and abs(plant.truth().height_m) < 1e-9


def test_slack_is_flagged_and_tension_clamped_at_zero():
    plant = _plant('sim.start=airborne', 'wind.speed_mps=8', pulses=(2000, 1500))   # full pay-out, weak wind
    plant.step(3.0)
    tr = plant.truth()
    assert tr.events & ev.EVENT_SLACK and tr.tether_state == 'slack'
    assert tr.tension_n == 0.0
    assert tr.cable_length_m > tr.glider_distance_m   # more cable out than the glider takes up


def test_stall_flagged_below_15mps_airspeed():
    plant = _plant('sim.start=airborne', 'wind.speed_mps=12')
    stalled = []
    for _ in range(100):
        plant.step(0.1)
        tr = plant.truth()
        stalled.append((tr.airspeed_mps < 15.0, bool(tr.events & ev.EVENT_STALL)))
    assert any(s for s, _ in stalled)
    assert sum(a == b for a, b in stalled) >= 95   # the flag follows the airspeed (one step of lag at most)


def test_crash_flagged_and_the_glider_stops_there():
    plant = _plant('sim.start=airborne', 'wind.speed_mps=5')
    while plant.t < 120 and not plant.events & ev.EVENT_CRASH:
        plant.step(0.5)
    assert plant.events & ev.EVENT_CRASH
    pos = plant.truth().glider_position_m
    plant.step(5.0)
    assert plant.truth().glider_position_m == pos and pos[2] >= -0.5


def test_cable_release_detaches_for_good():
    plant = _plant('sim.start=airborne', 'glider.pitch_setpoint_deg=8')
    plant.step(2.0)
    assert plant.truth().tension_n > 20.0
    assert plant.release_cable() is True
    plant.step(2.0)
    tr = plant.truth()
    assert tr.events & ev.EVENT_RELEASED and tr.tension_n == 0.0 and tr.tether_state == 'detached'
    assert plant.release_cable() is False


def test_sabertooth_rc_mapping():
    assert duty_from_pulse(1000) == -1.0 and duty_from_pulse(1500) == 0.0 and duty_from_pulse(2000) == 1.0
    assert duty_from_pulse(1750) == pytest.approx(0.5) and duty_from_pulse(2400) == 1.0


def test_sabertooth_applies_a_fraction_of_battery_voltage_and_times_out_when_pulses_stop():
    plant = _plant('sim.start=airborne', pulses=(1250, 1500))
    plant.step(0.05)
    tr = plant.truth()
    assert tr.main_voltage_v == pytest.approx(-0.5 * tr.battery_voltage_v, rel=1e-6)
    plant.set_pulses(None, None)
    plant.step(0.05)   # inside the 0.1 s R/C timeout: last output held
    assert plant.truth().main_voltage_v < -5.0 and not plant.truth().pulses_engaged
    plant.step(0.1)
    tr = plant.truth()
    assert tr.main_voltage_v == 0.0 and tr.storage_voltage_v == 0.0
    assert tr.pulse_age_s == pytest.approx(0.15)


def test_bad_pulses_are_refused_with_a_reason():
    plant = _plant()
    with pytest.raises(ValueError, match='main pulse'):
        plant.set_pulses(float('nan'), 1500)
    with pytest.raises(ValueError, match='storage pulse'):
        plant.set_pulses(1500, 'x')


def test_current_limit_50a_peak_then_25a_on_a_stalled_motor():
    plant = _plant('sim.start=airborne', pulses=(1000, 1500))
    plant.lock_winch()                    # stalled rotor: 24 V / 0.177 ohm would be ~135 A
    peak, late = 0.0, []
    while plant.t < 6.0:
        plant.step(0.02)
        tr = plant.truth()
        peak = max(peak, abs(tr.main_current_a))
        if plant.main_ch.heat_s >= plant.main_ch.p.peak_budget_s:
            late.append(abs(tr.main_current_a))
    assert peak == pytest.approx(50.0, abs=1e-6)
    assert late and max(late) == pytest.approx(25.0, abs=1e-6)


def test_battery_sags_at_launch():
    plant = _plant(pulses=(1000, 1250))   # launch: main full reverse, storage -12 V
    plant.set_pitch_setpoint(math.radians(15))
    peak, v_min = 0.0, 30.0
    while plant.t < 8.0:
        plant.step(0.02)
        tr = plant.truth()
        peak = max(peak, abs(tr.main_current_a))
        v_min = min(v_min, tr.battery_voltage_v)
    assert 25.0 < peak <= 50.0 + 1e-6
    sag = 1.0 - v_min / 25.4
    assert 0.1 < sag < 0.4   # Figure 10.32 shows ~20 % at launch


def test_regeneration_charges_the_battery():
    plant = _plant('sim.start=airborne', 'glider.pitch_setpoint_deg=12', pulses=(1650, 1560))
    plant.step(20.0)
    tr = plant.truth()
    assert tr.main_current_a < 0 and tr.cable_speed_mps > 0   # driven past free speed: generating
    assert tr.battery_current_a < 0 and tr.battery_voltage_v > 25.4


def test_faults_inject_and_clear():
    plant = _plant('sim.start=airborne', 'glider.pitch_setpoint_deg=8')
    plant.step(1.0)
    v0 = plant.truth().battery_voltage_v
    plant.set_pulses(1500, 1500)
    plant.inject_fault('battery_sag', True, value=4.0)
    assert plant.truth().battery_voltage_v == pytest.approx(v0 - 4.0, abs=0.3)
    w0 = plant.truth().wind_mps[0]
    plant.inject_fault('gust', True, value=6.0, duration_s=2.0)
    plant.step(1.0)
    assert plant.truth().wind_mps[0] == pytest.approx(w0 - 6.0, abs=0.01)   # the 1 - cos gust's peak
    plant.step(1.5)
    assert not plant.faults & FAULTS['gust'] and plant.truth().wind_mps[0] == pytest.approx(w0)
    plant.inject_fault('stall', True)
    assert plant.truth().pitch_setpoint_rad > math.radians(30)
    plant.inject_fault('stall', False)
    plant.inject_fault('storage_overspeed', True)
    assert abs(plant.truth().storage_motor_speed_radps) > 12.0 / 0.0094
    plant.inject_fault('link_loss', True, duration_s=0.5)
    assert plant.truth().active_faults & FAULTS['link_loss']
    plant.step(0.6)
    assert not plant.truth().active_faults & FAULTS['link_loss']
    plant.inject_fault('cable_break', True)
    plant.step(0.1)
    assert plant.truth().tension_n == 0.0 and plant.events & ev.EVENT_RELEASED
    with pytest.raises(ValueError, match='unknown fault'):
        plant.inject_fault('gremlins', True)
    with pytest.raises(ValueError, match='duration_s'):
        plant.inject_fault('gust', True, duration_s=-1)


def test_glider_pulled_into_the_winch_is_a_crash_not_a_division_by_zero():
    plant = _plant('glider.ground_length_m=3', pulses=(1000, 1250))   # on the ground, 3 m out, full reel-in
    plant.set_pitch_setpoint(0.0)
    plant.step(5.0)
    tr = plant.truth()
    assert tr.events & ev.EVENT_CRASH and tr.glider_distance_m > 0.5
    plant.release_cable()
    plant.step(20.0)
    assert plant.truth().cable_length_m >= 0.0   # the winch stops at an empty drum
