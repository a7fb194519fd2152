"""The safety state machine: each trip drives neutral, raises its bit with a cause, and clears as documented."""
import math

import pytest

from kite_winch_driver import safety as S
from kite_winch_driver.conversions import ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_winch_driver.safety import Safety, SafetySettings

FRAME = 0.02


class Rig:
    """Feeds a Safety like the driver node does: sensors every 8 ms, commands and frames every 20 ms."""

    def __init__(self, **settings):
        self.s = Safety(SafetySettings(**settings))
        self.t = 0.0
        self.seq = 0
        self.main_a, self.storage_a, self.battery_v = 0.0, 0.0, 24.0
        self.encoder = True
        self.commands = True
        self.main_v, self.storage_v, self.arm = 6.0, 0.0, True
        self.s.activate(self.t)

    def run(self, duration_s):
        out = None
        end = self.t + duration_s
        n = 0
        while self.t < end - 1e-9:
            self.t += 0.004
            n += 1
            if n % 2 == 0:
                self.s.on_analog(self.t, ratio_from_1122_current(self.main_a), ratio_from_1122_current(self.storage_a),
                                 sensor_v_from_1135_voltage(self.battery_v))
                if self.encoder:
                    self.s.on_encoder(self.t, n, self.t)
            if n % 5 == 0:
                if self.commands:
                    self.seq += 1
                    self.s.on_command(self.t, self.main_v, self.storage_v, self.arm, self.seq)
                out = self.s.frame(self.t)
        return out


def neutral(out):
    return out.main_pulse_us == 1500.0 and out.storage_pulse_us == 1500.0


def test_starts_not_armed_then_follows_armed_commands_with_slew():
    r = Rig()
    r.arm = False
    out = r.run(0.2)
    assert neutral(out) and out.faults == S.NOT_ARMED and 'arm=true' in out.cause
    r.arm = True
    out = r.run(0.02)
    assert out.faults == 0 and 1500 < out.main_pulse_us <= 1550.0   # slew: 2500 us/s * 20 ms
    out = r.run(0.5)
    assert out.main_pulse_us == pytest.approx(1625.0)                 # 6 V of 24 V
    assert out.main_applied_v == pytest.approx(6.0)
    assert out.engaged


def test_watchdog_neutral_within_one_frame_and_latched_until_arm():
    r = Rig()
    r.run(0.5)
    r.commands = False
    t_last = r.t                                      # the last command was at or before now
    outs = []
    for _ in range(10):
        outs.append((r.t, r.run(FRAME)))
    first = next(t for t, o in outs if neutral(o))
    assert first - t_last <= 0.1 + FRAME + 1e-9
    assert outs[-1][1].faults & S.COMMAND_STALE and outs[-1][1].faults & S.NOT_ARMED
    assert 'watchdog' in outs[-1][1].cause
    # commands back without arm: still latched
    r.commands, r.arm = True, False
    assert neutral(r.run(0.2)) and r.s.faults & S.COMMAND_STALE
    r.arm = True
    out = r.run(0.5)
    assert out.faults == 0 and out.main_pulse_us == pytest.approx(1625.0)


def test_estop_neutral_at_once_latched_and_rearm():
    r = Rig()
    r.run(0.5)
    r.s.estop(r.t, 'test')
    out = r.s.frame(r.t)
    assert neutral(out) and out.faults & S.ESTOP and 'e-stop by test' in out.cause
    assert neutral(r.run(0.3))                      # arm=true commands do not clear an e-stop
    ok, msg = r.s.rearm(r.t, 'test')
    assert ok and 'ESTOP' in msg
    assert r.s.faults == S.NOT_ARMED
    assert r.run(0.5).main_pulse_us == pytest.approx(1625.0)


def test_main_peak_current_trip_after_its_hold():
    r = Rig()
    r.run(0.3)
    r.main_a = -31.0
    assert not r.run(2.5).faults                      # a launch may sit above the peak for a while
    out = r.run(0.6)
    assert neutral(out) and out.faults & S.MAIN_OVERCURRENT and '29 A' in out.cause
    r.main_a = 0.0
    r.run(0.1)
    assert r.s.rearm(r.t, 'test')[0]


def test_main_peak_rearm_refused_while_above_the_peak():
    r = Rig(main_peak_hold_s=0.02)
    r.run(0.3)
    r.main_a = -31.0
    out = r.run(0.1)
    assert neutral(out) and out.faults & S.MAIN_OVERCURRENT
    ok, msg = r.s.rearm(r.t, 'test')
    assert not ok and 'main current' in msg


def test_sensor_rail_counts_as_current_at_the_rail():
    r = Rig(main_peak_hold_s=0.1)
    r.run(0.3)
    for _ in range(40):                               # saturated 1122: ratio 0.0 = -37.9 A
        r.t += 0.008
        r.s.on_analog(r.t, 0.0, 0.5, sensor_v_from_1135_voltage(24.0))
    out = r.s.frame(r.t)
    assert out.faults & S.MAIN_OVERCURRENT and not out.faults & S.SENSOR_RANGE
    assert r.s.readings.main_current_a == pytest.approx(-37.8787)


def test_single_noisy_sample_above_peak_does_not_trip():
    r = Rig(main_peak_hold_s=0.02)
    r.run(0.3)
    r.s.on_analog(r.t + 0.001, ratio_from_1122_current(35.0), 0.5, sensor_v_from_1135_voltage(24.0))
    assert not r.run(0.2).faults


def test_main_i2t_trip_against_continuous_rating():
    tau = 60.0
    r = Rig(main_thermal_time_constant_s=tau)
    r.run(0.2)
    r.main_a = 20.0                                   # below the 29 A peak, above 12.5 A continuous
    out = None
    while not r.s.faults and r.t < 60.0:
        out = r.run(0.1)
    assert out.faults & S.MAIN_OVERCURRENT and 'I^2t' in out.cause and neutral(out)
    # heat = i^2 (1 - exp(-t / tau)) reaches 12.5^2 at t = -tau ln(1 - 12.5^2 / 20^2)
    expected = 0.2 - tau * math.log(1 - 12.5 ** 2 / 20.0 ** 2)
    assert expected - 0.3 < r.t < expected + 0.3
    ok, msg = r.s.rearm(r.t, 'test')
    assert not ok and 'hot' in msg                   # must cool first
    # 12 A (below the rating) never trips, and pauses let a 20 A duty cycle with RMS < 12.5 A run forever
    r2 = Rig(main_thermal_time_constant_s=tau)
    r2.main_a = 12.0
    assert not r2.run(240.0).faults
    r3 = Rig(main_thermal_time_constant_s=tau)
    for _ in range(12):                               # 20 A for 5 s, 0 A for 10 s: RMS 11.5 A
        r3.main_a = 20.0
        r3.run(5.0)
        r3.main_a = 0.0
        r3.run(10.0)
    assert not r3.s.faults


def test_storage_overspeed_trip():
    r = Rig()
    r.storage_v, r.storage_a = 12.0, 4.0
    r.run(0.5)
    assert not r.s.faults
    r.storage_a = -20.0         # driven by the drum: (12 + 0.4615*20)/0.0094 = 2259 rad/s
    out = r.run(0.3)
    assert neutral(out) and out.faults & S.STORAGE_OVERSPEED and 'rad/s' in out.cause


def test_undervoltage_trip_after_hold_not_on_launch_sag():
    r = Rig()
    r.run(0.3)
    r.battery_v = 19.2                                # 20 % launch sag (Figure 10.32): fine
    assert not r.run(3.0).faults
    r.battery_v = 17.0
    assert not r.run(1.5).faults                      # hold 2 s
    out = r.run(1.0)
    assert neutral(out) and out.faults & S.UNDERVOLTAGE and '17.00 V' in out.cause
    r.battery_v = 18.5
    r.run(0.1)
    ok, msg = r.s.rearm(r.t, 'test')
    assert not ok and 'battery' in msg                # hysteresis: needs 19 V
    r.battery_v = 24.0
    r.run(0.1)
    assert r.s.rearm(r.t, 'test')[0]


def test_encoder_stale_only_while_current_flows():
    r = Rig()
    r.run(0.3)
    r.encoder = False
    assert not r.run(1.0).faults                      # no current: a still motor sends no events
    r.main_a = 8.0
    out = r.run(0.4)
    assert neutral(out) and out.faults & S.ENCODER_STALE and 'encoder' in out.cause


def test_sensor_out_of_range_trips_and_keeps_last_good_value():
    r = Rig()
    r.main_a = 5.0
    r.run(0.3)
    r.s.on_analog(r.t, 1.2, 0.5, sensor_v_from_1135_voltage(24.0))
    out = r.s.frame(r.t)
    assert neutral(out) and out.faults & S.SENSOR_RANGE and 'main current sensor' in out.cause
    assert r.s.readings.main_current_a == pytest.approx(5.0)
    r.s.on_analog(r.t, 0.5, 0.5, float('nan'))
    assert not r.s.rearm(r.t, 'test')[0]


def test_device_detach_and_silent_sensors():
    r = Rig()
    r.run(0.3)
    r.s.on_device(r.t, 'servo 1061 #98473', False, 'AdvancedServo 98473 detached')
    out = r.s.frame(r.t)
    assert neutral(out) and out.faults & S.DEVICE_DETACHED and '98473' in out.cause
    assert not r.s.rearm(r.t, 'test')[0]
    r.s.on_device(r.t, 'servo 1061 #98473', True)
    assert r.s.rearm(r.t, 'test')[0]
    # analog readings stop: the seam went away
    r2 = Rig()
    r2.run(0.3)
    t0 = r2.t
    while r2.t < t0 + 1.0:
        r2.t += FRAME
        r2.s.on_command(r2.t, 6.0, 0.0, True, 0)
        out = r2.s.frame(r2.t)
        if out.faults & S.DEVICE_DETACHED:
            break
    assert neutral(out) and 'no analog sensor reading' in out.cause
    assert r2.t - t0 <= 0.5 + 2 * FRAME


def test_new_faults_are_reported_once():
    r = Rig()
    r.run(0.2)
    r.s.estop(r.t, 'a')
    r.s.estop(r.t, 'b')
    assert r.s.take_new_faults() == [(S.ESTOP, 'e-stop by a')]
    assert r.s.take_new_faults() == []


def test_storage_overdrive_window_bounded():
    r = Rig()
    r.storage_v, r.storage_a = -23.0, -8.0            # launch: storage overdriven (Figure 10.3)
    out = r.run(1.0)
    assert out.storage_pulse_us == pytest.approx(1500 - 500 * 23 / 24) and not out.storage_saturated
    assert any('opened' in line for line in r.s.take_log())
    out = r.run(1.0)                                  # past the 1.5 s window: back to the 1250 us limit
    assert out.storage_pulse_us == 1250.0 and out.storage_saturated
    assert any('used up' in line for line in r.s.take_log())
    assert not out.faults


def test_inactive_is_neutral_and_disengaged():
    s = Safety()
    out = s.frame(0.0)
    assert neutral(out) and not out.engaged


def test_waiting_for_first_readings_holds_neutral_without_latching():
    s = Safety()
    s.activate(0.0)
    s.on_command(1.99, 6.0, 0.0, True, 1)
    out = s.frame(2.0)
    assert neutral(out) and out.faults & S.DEVICE_DETACHED and 'first sensor readings' in out.cause
    assert s.take_new_faults() == []
    s.on_analog(2.01, ratio_from_1122_current(0.0), ratio_from_1122_current(0.0), sensor_v_from_1135_voltage(24.0))
    s.on_command(2.02, 6.0, 0.0, True, 2)
    out = s.frame(2.03)
    assert out.faults == 0 and out.main_pulse_us > 1500.0


def test_storage_unloaded_runaway_trip_and_no_trip_when_loaded():
    r = Rig()
    r.storage_v, r.storage_a = 8.0, 4.0            # holding the drum taut: 4 A (field value)
    assert not r.run(2.0).faults
    r.storage_a = 0.0                              # belt slipped (kite_sim storage_overspeed): no current
    out = r.run(0.4)
    assert not out.faults                          # not within the 0.5 s hold
    out = r.run(0.6)
    assert neutral(out) and out.faults & S.STORAGE_OVERSPEED and 'unloaded' in out.cause
    # at a low storage voltage no current is normal: no trip
    r2 = Rig()
    r2.storage_v, r2.storage_a = 2.0, 0.0
    assert not r2.run(2.0).faults
