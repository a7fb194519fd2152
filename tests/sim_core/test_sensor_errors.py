"""The prototype is not the datasheet: sensor zero offsets, gain errors, a current sensor mounted the other way
and an encoder that counts down (scenario keys sensors.*; what kite calibrate and kite preflight find)."""
import pytest

from kite_common.yamlfile import ConfigError
from kite_model.phidgets import current_from_1122_ratio, voltage_from_1135
from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_sim.sensors import AnalogParams, AnalogSensors, Encoder


def test_offsets_and_gain_errors_change_the_readings_as_gain_times_true_plus_offset():
    p = AnalogParams(current_noise_a=0.0, voltage_noise_v=0.0, ratio_step=0.0, volts_step=0.0,
                     main_current_offset_a=0.8, main_current_gain=1.03, storage_current_offset_a=-0.5,
                     storage_current_gain=1.03, battery_offset_v=0.2, battery_gain=0.97)
    r = AnalogSensors(p).read(10.0, 4.0, 24.0)
    assert current_from_1122_ratio(r.main_current_ratio) == pytest.approx(1.03 * 10.0 + 0.8)
    assert current_from_1122_ratio(r.storage_current_ratio) == pytest.approx(1.03 * 4.0 - 0.5)
    assert voltage_from_1135(r.battery_sensor_v) == pytest.approx(0.97 * 24.0 + 0.2)


def test_the_defaults_leave_every_reading_as_it_was():
    plain, same = AnalogSensors(AnalogParams()), AnalogSensors(load_scenario('baseline').analog_params())
    for main_a, storage_a, battery_v in ((0.0, 0.0, 25.4), (-17.3, 2.2, 21.0), (37.0, -1.0, 24.0)):
        assert plain.read(main_a, storage_a, battery_v) == same.read(main_a, storage_a, battery_v)


def test_a_reversed_current_sensor_reads_the_other_sign():
    p = AnalogParams(current_noise_a=0.0, ratio_step=0.0, main_current_reversed=True)
    assert current_from_1122_ratio(AnalogSensors(p).read(5.0, 0.0, 24.0).main_current_ratio) == pytest.approx(-5.0)


def test_scenario_keys_set_them_and_bad_values_are_refused():
    sc = load_scenario('baseline', ['sensors.main_current_offset_a=0.8', 'sensors.main_current_gain=1.03',
                                    'sensors.storage_current_offset_a=-0.5', 'sensors.encoder_reversed=true'])
    p = sc.analog_params()
    assert (p.main_current_offset_a, p.main_current_gain, p.storage_current_offset_a) == (0.8, 1.03, -0.5)
    assert sc.encoder_reversed and not load_scenario('baseline').encoder_reversed
    with pytest.raises(ConfigError, match='sensors.main_current_gain'):
        load_scenario('baseline', ['sensors.main_current_gain=3'])
    with pytest.raises(ConfigError, match='sensors.encoder_reversed'):
        load_scenario('baseline', ['sensors.encoder_reversed=maybe'])


def test_an_encoder_wired_reversed_counts_down_while_the_cable_pays_out_without_a_jump():
    enc = Encoder()
    enc.reset_to(100.0, 0.0)
    before = enc.reported
    enc.set_reversed(True)
    assert enc.reported == -before
    ev = enc.sample(0.008, 101.0)                    # the motor turned + (pay-out)
    assert ev.position_change < 0 and abs(ev.position_change) < 1000
    plant = Plant(load_scenario('baseline', ['sim.start=airborne']))
    plant.encoder.set_reversed(True)                # what the sim node does for sensors.encoder_reversed
    plant.set_pulses(1700, 1500)                    # pay out
    events = []
    for _ in range(20):
        plant.step(0.05)
        events += plant.encoder_events()
    assert events and sum(e.position_change for e in events) < 0
    assert plant.truth().cable_speed_mps > 0
