"""The driver's main current clamp (current_clamp.py): each frame's main voltage within the window around the
newest reading's back emf (eq 3.25) that keeps the current under main_clamp_current_a."""
import pytest
from test_safety import Rig, feed

from kite_winch_driver.current_clamp import CurrentClamp
from kite_winch_driver.safety import SafetySettings

R = SafetySettings().winch.resistance_ohm
LIMIT = SafetySettings().main_clamp_current_a


def test_a_command_inside_the_window_passes_and_one_past_it_is_held_at_the_limit():
    c = CurrentClamp()
    assert c.clamp(9.0, LIMIT, R) == (9.0, False)          # no reading yet: nothing to judge by
    c.observe(0.0, -5.0, -7.8, R, 0.02)                               # reeling in: emf -6.9 V
    emf = -7.8 + 5.0 * R
    assert c.clamp(-8.5, LIMIT, R) == (-8.5, False)
    # the reel-in voltage held while the glider stops the drum, or 0 V at a drum the glider runs out: each is
    # clamped to the voltage that drives exactly the limit
    v, changed = c.clamp(-14.0, LIMIT, R)
    assert changed and (v - emf) / R == pytest.approx(-LIMIT)
    c = CurrentClamp()
    c.observe(0.0, -10.0, 4.0, R, 0.02)
    emf = 4.0 + 10.0 * R                                    # generating at 1.2 m/s: emf 5.8 V
    v, changed = c.clamp(0.0, LIMIT, R)
    assert changed and (v - emf) / R == pytest.approx(-LIMIT)
    v, changed = c.clamp(24.0, LIMIT, R)
    assert changed and (v - emf) / R == pytest.approx(LIMIT)
    assert c.frames == 2


def test_a_reading_right_after_a_voltage_step_is_judged_at_the_voltage_before_it():
    c = CurrentClamp()
    c.observe(0.0, -2.0, 3.0, R, 0.02)
    c.observe(0.008, -2.0, 9.0, R, 0.02)          # the step is reported before the motor has it
    assert c.emf_v == pytest.approx(3.0 + 2.0 * R)
    c.observe(0.016, 30.0, 9.0, R, 0.02)
    assert c.emf_v == pytest.approx(9.0 - 30.0 * R)


def test_the_safety_clamps_each_frame_on_its_newest_reading_and_neutral_stays_neutral():
    r = Rig(noise_a=0.0, pulse_slew_us_per_s=100000.0)    # the slew out of the way: the clamp alone
    r.main_v = 0.0
    r.run(0.2)
    # a reading of -20 A at 0 V applied (a drum the glider pulls out, emf 3.5 V): a 0 V command is inside the 27 A
    # window, a -3 V one (the reel-in voltage held on a stale estimate) is clamped to the limit
    out = feed(r, -20.0, n=10)                              # 80 ms: the emf's rate has settled
    assert out.main_applied_v == pytest.approx(0.0, abs=1e-9)
    r.main_v = -3.0
    out = feed(r, -20.0)
    emf = 0.0 + 20.0 * R
    assert (out.main_applied_v - emf) / R == pytest.approx(-LIMIT, abs=0.3)     # a 1 us pulse step is 0.27 A
    assert r.s.clamp.frames >= 1
    # a trip's neutral is not the clamp's business
    r.s.estop(r.t, 'test')
    out = r.s.frame(r.t)
    assert out.main_pulse_us == 1500.0


def test_a_rising_emf_tightens_the_window_one_frame_ahead():
    # the glider runs the drum out at 12 m/s^2: the emf rises 56 V/s; at 0 V the current one frame on is past
    # the limit, so 0 V is refused now, not one frame late
    c = CurrentClamp()
    for k in range(8):
        t = 0.008 * k
        emf = 2.0 + 56.0 * t
        c.observe(t, -10.0, emf - 10.0 * R, R, 0.02)
    assert c.emf_ahead_v == pytest.approx(c.emf_v + 56.0 * 0.02)
    v, changed = c.clamp(0.0, LIMIT, R)
    assert changed and v == pytest.approx(c.emf_ahead_v - LIMIT * R)


def test_a_main_reading_out_of_range_leaves_no_clamp_on_an_old_emf():
    r = Rig(noise_a=0.0, current_ratio_max=0.98)             # the band test_driver_with_sim's faults use
    r.main_v = 0.0
    r.run(0.2)
    feed(r, -20.0, n=10)
    assert r.s.clamp.emf_v is not None
    feed(r, ratio=1.0)                                       # a wire shorted to +5 V: outside the valid band
    assert r.s.clamp.emf_v is None
