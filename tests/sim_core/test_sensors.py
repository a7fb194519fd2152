"""Phidget sensor models: encoder events and counts, 1122/1135 conversions with noise and quantisation."""
import math
import statistics

import pytest

from kite_model.phidgets import counts_from_motor_angle as counts_from_angle
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_sim.sensors import AnalogParams, AnalogSensors, Encoder


def test_4096_counts_per_motor_revolution():
    for revs in (1, 2, 10, -3):
        assert counts_from_angle(2 * math.pi * revs + 1e-9) == 4096 * revs
    enc = Encoder()
    enc.reset_to(0.0, 0.0)
    ev = enc.sample(0.008, 2 * math.pi + 1e-9)
    assert ev.position == 4096 and ev.position_change == 4096 and ev.time_change_ms == pytest.approx(8.0)


def test_plant_encoder_events_never_closer_than_8ms_and_track_the_cable():
    plant = Plant(load_scenario('baseline', ['sim.start=airborne', 'glider.pitch_setpoint_deg=10']))
    plant.set_pulses(1300, 1350)   # reel in
    start = plant.encoder.reported
    events = []
    for _ in range(100):
        plant.step(0.05)           # steps that are not multiples of 8 ms
        events += plant.encoder_events()
    assert len(events) > 400        # moving: ~one event per 8 ms
    times = [e.event_time_s for e in events]
    gaps = [b - a for a, b in zip(times[:-1], times[1:], strict=True)]
    assert min(gaps) >= 0.008 - 1e-9
    assert all(e.time_change_ms >= 8.0 - 1e-6 for e in events)
    assert sum(e.position_change for e in events) == events[-1].position - start
    # counts = motor angle * 4096 / 2 pi, motor angle = k * cable length (eq 3.25)
    expected = plant.winch.k * plant.truth().cable_length_m / (2 * math.pi) * 4096
    assert abs(events[-1].position - expected) < 4096 * plant.winch.k * 0.004 / (2 * math.pi) + 2


def test_encoder_counts_inside_a_step_follow_the_curved_path_when_the_end_speeds_are_given():
    # a drum decelerating at 5 m/s^2 from 1 m/s over one 20 ms step: a cubic through both ends' positions and
    # speeds is exact on that parabola, where a straight line between the ends is off by tens of counts
    enc, k, h, v0, acc = Encoder(), 160.0, 0.02, 1.0, -5.0
    enc.reset_to(0.0, 0.0)
    s1 = v0 * h + 0.5 * acc * h * h
    enc.sample_step(0.0, 0.0, h, s1, k, v0, v0 + acc * h)
    truth = [counts_from_angle(k * (v0 * t + 0.5 * acc * t * t)) for t in (0.008, 0.016)]
    assert [e.position for e in enc.take()] == truth
    line = counts_from_angle(k * s1 * 0.008 / h)
    assert abs(line - truth[0]) > 20


def test_encoder_dropout_fault_stops_events_and_recovery_reports_the_change():
    plant = Plant(load_scenario('baseline', ['sim.start=airborne']))
    plant.set_pulses(1300, 1350)
    plant.step(0.5)
    plant.encoder_events()
    plant.inject_fault('encoder_dropout', True)
    before = plant.encoder.reported
    plant.step(0.5)
    assert plant.encoder_events() == []
    plant.inject_fault('encoder_dropout', False)
    plant.step(0.1)
    ev = plant.encoder_events()
    assert ev and ev[0].position_change == ev[0].position - before and ev[0].time_change_ms > 500


def _inverse_1122(ratio):   # the driver's conversion, written here from the datasheet
    return ratio / 0.0132 - 37.8787


def _inverse_1135(volts):
    return (volts - 2.5) / 0.0681


def test_current_and_voltage_round_trip_within_the_quantisation_step():
    p = AnalogParams(current_noise_a=0.0, voltage_noise_v=0.0)
    s = AnalogSensors(p)
    half_a = 0.5 * p.ratio_step / 0.0132
    half_v = 0.5 * p.volts_step / 0.0681
    for i in range(-300, 301):
        amps = i * 0.1
        volts = 18.0 + (i + 300) * 0.017
        r = s.read(amps, -amps, volts)
        assert abs(_inverse_1122(r.main_current_ratio) - amps) <= half_a + 1e-9
        assert abs(_inverse_1122(r.storage_current_ratio) + amps) <= half_a + 1e-9
        assert abs(_inverse_1135(r.battery_sensor_v) - volts) <= half_v + 1e-9


def test_sensor_noise_has_the_configured_spread_and_no_bias():
    s = AnalogSensors(AnalogParams(current_noise_a=0.5, voltage_noise_v=0.1, seed=3))
    readings = [s.read(-12.0, 4.0, 24.0) for _ in range(4000)]
    main = [_inverse_1122(r.main_current_ratio) for r in readings]
    volts = [_inverse_1135(r.battery_sensor_v) for r in readings]
    assert statistics.mean(main) == pytest.approx(-12.0, abs=0.05)
    assert statistics.stdev(main) == pytest.approx(0.5, rel=0.1)
    assert statistics.mean(volts) == pytest.approx(24.0, abs=0.02)
    assert statistics.stdev(volts) == pytest.approx(0.1, rel=0.15)


def test_stuck_main_current_fault_freezes_the_reading():
    plant = Plant(load_scenario('baseline', ['sim.start=airborne']))
    plant.set_pulses(1500, 1500)
    first = plant.analog().main_current_ratio
    plant.inject_fault('stuck_main_current', True)
    plant.set_pulses(1200, 1500)
    plant.step(1.0)
    assert plant.analog().main_current_ratio == first
    assert abs(plant.truth().main_current_a - _inverse_1122(first)) > 2.0   # the truth moved on
    plant.inject_fault('stuck_main_current', False)
    assert plant.analog().main_current_ratio != first
