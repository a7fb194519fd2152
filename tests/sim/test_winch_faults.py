"""The winch faults of the plant (no rclpy): drum jam, broken/shorted 1122 signal wire, InterfaceKit detach."""
import os
import re

import pytest

from kite_model.phidgets import ratio_from_1122_current as ratio_from_current
from kite_model.winch import THESIS_WINCH
from kite_sim.plant import BROKEN_WIRE_RATIO, FAULTS, Plant
from kite_sim.scenario import load_scenario

R_MAIN = THESIS_WINCH.main.resistance_ohm
SRV = os.path.join(os.path.dirname(__file__), '..', '..', 'src', 'kite_interfaces', 'srv', 'SimFault.srv')


def _plant(main_v=0.0):
    p = Plant(load_scenario('baseline'))
    p.set_pulses(1500.0 + 500.0 * main_v / p.truth().battery_voltage_v, 1500.0)
    return p


def test_fault_bits_match_the_service_constants():
    text = open(SRV).read()
    consts = {m.group(1).lower(): int(m.group(2)) for m in re.finditer(r'uint32 FAULT_(\w+) = (\d+)', text)}
    assert consts == FAULTS
    assert (FAULTS['drum_jam'], FAULTS['sensor_wire'], FAULTS['analog_detach']) == (256, 512, 1024)


@pytest.mark.parametrize('main_v,lo_a,hi_a', [(6.0, 29.0, 50.0), (3.0, 12.5, 29.0)])
def test_drum_jam_holds_the_drum_and_the_current_goes_to_v_over_r(main_v, lo_a, hi_a):
    plant = _plant(main_v)
    plant.step(1.0)
    free = plant.truth()
    assert free.cable_speed_mps > 0.1 and abs(free.main_current_a) < lo_a   # paying out, back emf
    plant.encoder_events()
    bits = plant.inject_fault('drum_jam', True)
    assert bits & FAULTS['drum_jam']
    length = plant.truth().cable_length_m
    plant.step(0.5)
    tr = plant.truth()
    assert tr.cable_speed_mps == 0.0 and tr.motor_speed_radps == 0.0
    assert tr.cable_length_m == pytest.approx(length, abs=1e-12)
    assert tr.main_current_a == pytest.approx(tr.main_voltage_v / R_MAIN, rel=1e-6)   # eq 3.27, w = 0
    assert lo_a < tr.main_current_a < hi_a
    assert plant.encoder_events() == []                 # a still drum: no position change to report
    ratio = plant.analog().main_current_ratio           # the 1122 sees it
    assert ratio == pytest.approx(ratio_from_current(tr.main_current_a), abs=0.01)
    plant.inject_fault('drum_jam', False)
    plant.step(0.5)
    assert plant.truth().cable_speed_mps > 0.1 and plant.encoder_events()


def test_drum_jam_with_a_duration_clears_itself():
    plant = _plant(6.0)
    plant.step(0.5)
    plant.inject_fault('drum_jam', True, duration_s=0.3)
    plant.step(0.2)
    assert plant.truth().cable_speed_mps == 0.0 and plant.faults & FAULTS['drum_jam']
    plant.step(0.4)
    assert not plant.faults & FAULTS['drum_jam'] and plant.truth().cable_speed_mps > 0.0


def test_drum_jam_on_a_slack_tether_holds_the_drum_only():
    plant = _plant(0.0)
    plant.release_cable()
    plant.set_pulses(1500.0 + 500.0 * 6.0 / plant.truth().battery_voltage_v, 1500.0)
    plant.step(0.5)
    assert plant.truth().cable_speed_mps > 0.5       # a free drum spins up
    plant.inject_fault('drum_jam', True)
    plant.step(0.5)
    tr = plant.truth()
    assert tr.cable_speed_mps == 0.0 and tr.main_current_a > 29.0


@pytest.mark.parametrize('value,expected', [(0.0, BROKEN_WIRE_RATIO), (1.0, 1.0), (0.02, 0.02)])
def test_sensor_wire_sets_the_main_ratio_only(value, expected):
    plant = _plant(0.0)
    plant.step(0.1)
    plant.inject_fault('sensor_wire', True, value=value)
    readings = [plant.analog() for _ in range(20)]
    assert all(r.main_current_ratio == expected for r in readings)   # a wire, not a sensor: no noise
    assert all(abs(r.storage_current_ratio - ratio_from_current(0.0)) < 0.02 for r in readings)
    assert all(2.5 < r.battery_sensor_v < 5.0 for r in readings)
    plant.inject_fault('sensor_wire', False)
    assert abs(plant.analog().main_current_ratio - ratio_from_current(plant.truth().main_current_a)) < 0.02


def test_sensor_wire_refuses_a_ratio_the_interfacekit_cannot_report():
    plant = _plant(0.0)
    for bad in (1.5, -0.1):
        with pytest.raises(ValueError, match=r'sensor_wire: value .* \[0, 1\]'):
            plant.inject_fault('sensor_wire', True, value=bad)
    assert plant.faults == 0 and plant.wire_ratio is None


def test_analog_detach_until_cleared_and_for_a_duration():
    plant = _plant(0.0)
    assert plant.analog_attached
    plant.inject_fault('analog_detach', True)
    plant.step(1.0)
    assert not plant.analog_attached and plant.truth().active_faults == FAULTS['analog_detach']
    plant.inject_fault('analog_detach', False)
    assert plant.analog_attached
    plant.inject_fault('analog_detach', True, duration_s=0.25)
    plant.step(0.2)
    assert not plant.analog_attached
    plant.step(0.1)
    assert plant.analog_attached and plant.faults == 0
