"""The safety state machine: each trip drives neutral, raises its bit with a cause, and clears as documented."""
import math
import random

import pytest

from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_winch_driver import safety as S
from kite_winch_driver.safety import Safety, SafetySettings

FRAME = 0.02


class Rig:
    """Feeds a Safety like the driver node does: sensors every 8 ms, commands and frames every 20 ms."""

    def __init__(self, noise_a=0.1, **settings):
        self.s = Safety(SafetySettings(**settings))
        self.noise_a = noise_a                    # a working 1122 is noisy: its reading is never frozen
        self.rng = random.Random(1)
        self.n = 0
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
        while self.t < end - 1e-9:
            self.t += 0.004
            self.n += 1
            n = self.n
            if n % 2 == 0:
                self.s.on_analog(self.t, ratio_from_1122_current(self.main_a + self.rng.gauss(0.0, self.noise_a)),
                                 ratio_from_1122_current(self.storage_a + self.rng.gauss(0.0, self.noise_a)),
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
    # one step from the full pulse to neutral: no slew over several frames on the way down
    assert all(o.main_pulse_us == pytest.approx(1625.0) for t, o in outs if t < first)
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


def feed(r, main_a=None, ratio=None, n=1, storage_a=None):
    """n analog readings 8 ms apart (a given main current or raw ratio), as the driver receives them."""
    for _ in range(n):
        r.t += 0.008
        main = ratio if ratio is not None else ratio_from_1122_current(main_a)
        storage = ratio_from_1122_current(r.storage_a if storage_a is None else storage_a)
        r.s.on_analog(r.t, main, storage, sensor_v_from_1135_voltage(24.0))
        r.s.on_encoder(r.t, int(r.t * 1000), r.t)
        r.s.on_command(r.t, r.main_v, r.storage_v, True, 0)
    return r.s.frame(r.t)


def test_main_peak_current_trips_after_four_readings_above_29_a():
    r = Rig()
    r.run(0.3)
    assert not feed(r, -31.0, n=3).faults                 # 3 readings (24 ms): a spike, not yet
    out = feed(r, -31.0)
    assert neutral(out) and out.faults & S.MAIN_OVERCURRENT
    assert '29 A' in out.cause and '4 readings' in out.cause
    r.main_a = 0.0
    r.run(0.1)
    assert r.s.rearm(r.t, 'test')[0]


def test_main_peak_needs_consecutive_readings():
    r = Rig()
    r.run(0.3)
    for _ in range(20):                                   # 3 above, 1 below, again and again: spikes
        feed(r, 33.0, n=3)
        feed(r, 20.0)
    assert not r.s.faults
    assert not feed(r, 28.9, n=10).faults                 # just below the peak, for as long as it likes


def test_main_peak_rearm_refused_while_above_the_peak():
    r = Rig()
    r.run(0.3)
    r.main_a = -31.0
    out = r.run(0.1)
    assert neutral(out) and out.faults & S.MAIN_OVERCURRENT
    ok, msg = r.s.rearm(r.t, 'test')
    assert not ok and 'main current' in msg


def test_sensor_rail_counts_as_current_above_the_peak():
    r = Rig()
    r.run(0.3)
    out = feed(r, ratio=0.0, n=4)                         # saturated 1122: ratio 0.0 = -37.9 A
    assert out.faults & S.MAIN_OVERCURRENT and not out.faults & S.SENSOR_RANGE
    assert r.s.readings.main_current_a == pytest.approx(-37.8787)


def test_single_noisy_sample_above_peak_does_not_trip():
    r = Rig()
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
    assert r.s.readings.main_current_a == pytest.approx(5.0, abs=0.5)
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
    # currents but no encoder position yet: the cable length is unknown, so still no drive
    assert neutral(out) and out.faults & S.DEVICE_DETACHED and 'no encoder reading' in out.cause
    assert s.take_new_faults() == []
    s.on_encoder(2.04, 0, 0.0)     # the 1047's position on attach (or the sim's position report)
    s.on_command(2.05, 6.0, 0.0, True, 3)
    out = s.frame(2.06)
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


class StuckRig(Rig):
    """A Rig whose main (or storage) 1122 can freeze at its last ratio, as kite_sim's stuck_main_current does."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.frozen = {}

    def freeze(self, which):
        self.frozen[which] = getattr(self.s.readings, f'{which}_ratio')

    def run(self, duration_s):
        real = self.s.on_analog

        def on_analog(t, main, storage, batt):
            real(t, self.frozen.get('main', main), self.frozen.get('storage', storage), batt)
        self.s.on_analog = on_analog
        try:
            return super().run(duration_s)
        finally:
            del self.s.on_analog


def test_stuck_main_current_sensor_trips_when_the_voltage_moves():
    r = StuckRig()
    r.main_a = 5.0
    r.run(1.0)
    r.freeze('main')
    assert not r.run(2.0).faults                     # frozen but nothing moved: a quiet sensor is no proof
    r.main_v = 2.0                                   # 6 V -> 2 V: a working sensor would read ~22 A less
    out = r.run(0.03)
    assert not out.faults                            # moved 1.2 V so far (slew 2500 us/s): not yet
    out = r.run(0.1)
    assert neutral(out) and out.faults & S.SENSOR_RANGE
    assert 'main current sensor stuck at 5.' in out.cause and 'voltage changed by 2.' in out.cause
    assert 'for 2.0' in out.cause                    # frozen since the freeze
    ok, msg = r.s.rearm(r.t, 'test')
    assert not ok and 'stuck' in msg                 # still frozen: refused
    del r.frozen['main']
    r.run(0.1)
    assert r.s.rearm(r.t, 'test')[0]


def test_stuck_main_current_sensor_trips_when_the_motor_speed_moves():
    r = StuckRig()
    r.main_a = 5.0
    r.run(1.0)
    r.freeze('main')
    r.encoder = False                                # the Rig's own encoder: 0.4 rad/s
    t = r.t
    while r.t < t + 1.0 and not r.s.faults:          # now 100 rad/s: 65 counts per 8 ms
        r.t += 0.008
        r.s.on_encoder(r.t, int((r.t - t) * 100 * 4096 / (2 * math.pi)), r.t)
        r.s.on_analog(r.t, r.frozen['main'], ratio_from_1122_current(0.0), sensor_v_from_1135_voltage(24.0))
        r.s.on_command(r.t, 6.0, 0.0, True, 0)
        r.s.frame(r.t)
    assert r.s.faults & S.SENSOR_RANGE and 'motor speed changed by' in r.s.cause


def test_stuck_storage_current_sensor_trips():
    r = StuckRig()
    r.storage_v, r.storage_a = 6.0, 3.0
    r.run(1.0)
    r.freeze('storage')
    r.storage_v = 10.0
    out = r.run(1.0)
    assert neutral(out) and out.faults & S.SENSOR_RANGE and 'storage current sensor stuck at 3.' in out.cause


def test_saturated_sensor_is_an_overcurrent_not_a_stuck_sensor():
    r = Rig()
    r.run(0.5)
    r.main_v = 20.0
    for _ in range(100):
        feed(r, ratio=1.0)
    assert r.s.faults & S.MAIN_OVERCURRENT and not r.s.faults & S.SENSOR_RANGE


def test_storage_speed_estimate_tolerates_pulse_lag_but_trips_a_real_overspeed():
    k_e, res = 0.0094, 0.4615
    r = Rig()
    r.storage_v, r.storage_a = 4.0, (4.0 - k_e * 1100.0) / res     # drum turning the motor at 1100 rad/s
    r.run(1.0)
    assert not r.s.faults
    r.storage_v = 12.0    # the readings keep showing the 4 V current for 0.2 s (pulses late to the Sabertooth):
    out = r.run(0.2)      # naive (12 V - R i) / K_e = 1951 rad/s > 1850
    assert not out.faults and r.s.readings.storage_speed_radps < 1850.0
    out = r.run(0.4)      # still that current at 12 V after the lag span: the motor really runs at 1951 rad/s
    assert neutral(out) and out.faults & S.STORAGE_OVERSPEED and 'rad/s' in out.cause


def test_late_delivered_readings_are_judged_by_their_reading_times():
    r = Rig()
    r.main_a = -20.0
    r.run(0.5)
    t_silent = r.t
    # DDS delivery stalls for 0.4 s: no reading arrives, frames and the watchdog keep running
    while r.t < t_silent + 0.4:
        r.t += FRAME
        r.s.on_command(r.t, 6.0, 0.0, True, 0)
        r.s.frame(r.t)
    # then the backlog arrives, encoder and analog interleaved, each stamped when it was read
    for k in range(1, 51):
        tk = t_silent + 0.008 * k
        r.s.on_encoder(tk, 1000 + k, tk)
        r.s.on_analog(tk, ratio_from_1122_current(-20.0 + 0.1 * (k % 3)), 0.5, sensor_v_from_1135_voltage(24.0))
    assert not r.s.faults & (S.ENCODER_STALE | S.DEVICE_DETACHED), r.s.cause


def test_reading_times_from_the_device_are_used_only_when_plausible():
    from kite_winch_driver.backends.base import Backend
    from kite_winch_driver.core import MAX_READING_AGE_S, DriverCore

    class Null(Backend):
        def configure(self, settings, sink, node=None): ...
        def activate(self): ...
        def write(self, main_pulse_us, storage_pulse_us): ...
        def go_safe(self): ...
        def close(self): ...
    now = [100.0]
    core = DriverCore(Null(), clock=lambda: now[0])
    assert core.reading_time(None) == 100.0
    assert core.reading_time(99.7) == 99.7                        # read 0.3 s ago, delivered now
    assert core.reading_time(100.5) == 100.0                      # not from the future
    assert core.reading_time(100.0 - MAX_READING_AGE_S - 1.0) == 100.0   # a wrong clock: arrival time
