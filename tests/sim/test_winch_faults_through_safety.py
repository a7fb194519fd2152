"""The new winch faults in the loop of the plant and the driver's safety core (in process, no rclpy, no DDS).

Plant time is the only clock, so these figures are the driver's own reaction, free of the machine's load
(tests/driver/test_driver_with_sim.py runs the same faults over DDS between the real processes).
"""
import math

import pytest

from kite_sim.plant import Plant
from kite_sim.scenario import load_scenario
from kite_winch_driver.safety import (
    DEVICE_DETACHED,
    ENCODER_STALE,
    MAIN_OVERCURRENT,
    SENSOR_RANGE,
    Safety,
    SafetySettings,
)

STEP_S, FRAME_EVERY = 0.004, 5          # 4 ms plant steps, a 20 ms servo frame every 5, a reading every 2


def run(main_v, fault, value=0.0, settings=SafetySettings(), until_s=3.0):
    """Drive `main_v` through the safety core for 1 s, inject the fault, run until the first trip; returns
    (first trip bit, its cause, trip time after the injection, largest |main current| read after it); the RMS
    of those readings is left in run.rms_a."""
    plant, safety = Plant(load_scenario('baseline')), Safety(settings)
    safety.activate(plant.t)
    t_fault, peak, n, seq, squares = None, 0.0, 0, 0, []
    while plant.t < until_s:
        plant.step(STEP_S)
        n, t = n + 1, plant.t
        if t_fault is None and t >= 1.0:
            plant.inject_fault(fault, True, value)
            t_fault = t
        for e in plant.encoder_events():
            safety.on_encoder(t, e.position, e.event_time_s)
        if n % 2 == 0 and plant.analog_attached:
            a = plant.analog()
            safety.on_analog(t, a.main_current_ratio, a.storage_current_ratio, a.battery_sensor_v)
            if t_fault is not None:
                peak = max(peak, abs(safety.readings.main_current_a))
                squares.append(safety.readings.main_current_a ** 2)
        seq += 1
        safety.on_command(t, main_v, 0.0, True, seq)
        if n % FRAME_EVERY == 0:
            out = safety.frame(t)
            plant.set_pulses(out.main_pulse_us, out.storage_pulse_us)
            new = safety.take_new_faults()
            if new:
                assert t_fault is not None, f'tripped before the fault: {new}'
                assert out.main_pulse_us == out.storage_pulse_us == 1500.0
                bit, cause = new[0]
                run.rms_a = math.sqrt(sum(squares) / len(squares)) if squares else 0.0
                return bit, cause, t - t_fault, peak
    raise AssertionError(f'{fault}: no trip by t = {until_s} s')


def test_drum_jam_at_6v_trips_the_peak_in_4_readings():
    # the trip itself: the current clamp (next test) out of the way
    bit, cause, dt, peak = run(6.0, 'drum_jam', settings=SafetySettings(main_clamp_current_a=50.0))
    print(f'drum_jam 6 V: {cause} after {dt * 1000:.0f} ms (peak reading {peak:.1f} A)')
    assert bit == MAIN_OVERCURRENT and 'peak for 4 readings' in cause
    assert peak > 29.0 and 0.024 <= dt <= 0.032 + 0.020     # 4 readings at 125 Hz, then the next frame


def test_drum_jam_at_6v_is_held_under_the_peak_by_the_clamp_and_the_stale_encoder_ends_it():
    # 6 V into a jammed drum (no back emf) would drive 34 A: the clamp holds the next frames at 27 A's voltage;
    # the silent encoder with current flowing trips within encoder_stale_s. The readings before the next frame
    # still show the 6 V current (34 A), fewer than the peak's 4
    bit, cause, dt, peak = run(6.0, 'drum_jam')
    print(f'drum_jam 6 V with the clamp: {cause} after {dt:.3f} s (peak reading {peak:.1f} A)')
    assert bit == ENCODER_STALE and peak > 29.0
    held_a = float(cause.split('main current is ')[1].split(' A')[0])
    assert 25.0 < held_a < SafetySettings().main_clamp_current_a + 0.5
    assert 0.25 <= dt <= 0.25 + 0.03


def test_drum_jam_at_3v_with_default_settings_trips_the_stale_encoder_first():
    bit, cause, dt, peak = run(3.0, 'drum_jam')
    print(f'drum_jam 3 V, defaults: {cause} after {dt:.3f} s (reading {peak:.1f} A)')
    assert bit == ENCODER_STALE and 12.5 < peak < 29.0
    assert 0.25 <= dt <= 0.25 + 0.03                       # encoder_stale_s, to a reading and a frame


def test_drum_jam_at_3v_trips_the_i2t_when_the_encoder_check_is_set_above_it():
    tau = 1.0
    bit, cause, dt, peak = run(3.0, 'drum_jam', settings=SafetySettings(main_thermal_time_constant_s=tau,
                                                                       encoder_stale_current_a=20.0))
    expected = -tau * math.log(1.0 - 12.5 ** 2 / run.rms_a ** 2)   # first-order heating from ~cold
    print(f'drum_jam 3 V, tau {tau:g} s: {cause} after {dt:.3f} s (model {expected:.3f} s at the readings\' '
          f'RMS {run.rms_a:.2f} A)')
    assert bit == MAIN_OVERCURRENT and 'I^2t' in cause and 12.5 < peak < 29.0
    assert dt == pytest.approx(expected, abs=0.03)          # + up to one reading and one frame


def test_broken_sensor_wire_reads_as_the_rail_with_the_default_band():
    bit, cause, dt, _ = run(6.0, 'sensor_wire', 0.0)
    print(f'sensor_wire 0.0, default band: {cause} after {dt * 1000:.0f} ms')
    assert bit == MAIN_OVERCURRENT and 'peak for 4 readings' in cause and '-37.9 A' in cause


@pytest.mark.parametrize('ratio', [0.0, 1.0])
def test_broken_or_shorted_wire_is_out_of_range_with_a_narrowed_band(ratio):
    bit, cause, dt, _ = run(6.0, 'sensor_wire', ratio, SafetySettings(current_ratio_min=0.02, current_ratio_max=0.98))
    print(f'sensor_wire {ratio}: {cause} after {dt * 1000:.0f} ms')
    assert bit == SENSOR_RANGE and f'ratio = {ratio!r} outside its valid range [0.02, 0.98]' in cause
    assert dt <= 0.008 + 0.020                               # the next reading, then the next frame


def test_analog_detach_trips_after_the_sensor_timeout():
    bit, cause, dt, _ = run(6.0, 'analog_detach')
    print(f'analog_detach: {cause} after {dt:.3f} s')
    assert bit == DEVICE_DETACHED and 'no analog sensor reading' in cause
    assert 0.5 <= dt <= 0.5 + 0.03
