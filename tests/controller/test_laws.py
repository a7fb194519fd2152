"""Each law against the thesis's code, with numbers (Figures 10.3, 10.8, 10.12; 10.3.3; Ch. 6)."""
import math

import pytest

from kite_control.control.deploy_law import StorageCurrentLoop, deploy_voltage
from kite_control.control.launch_profile import launch_voltages
from kite_control.control.pi import PI
from kite_control.control.relay import PHASE_REEL_IN, PHASE_REEL_OUT, LengthRelay, pitch_schedule
from kite_control.control.retrieve_law import RetrieveCurrentLoop
from kite_control.control.stop_ramp import stop_voltages

R, KE = 0.177, 0.0491


@pytest.mark.parametrize('t, vs, vm', [
    (0.1, -12.0, -1.6),            # storage -12 V; main 0 -> -24 V over 1.5 s: -24*0.1/1.5
    (0.7, -18.0, -11.2),           # overdrive: -12 - 12*(0.7-0.2); main -24*0.7/1.5
    (1.5, -12.0, -24.0),           # hold
    (20.0 - 2.5, -6.0, -12.0),     # tTot - 2.5 s: halfway down the 5 s ramp
    (1.19, -23.88, -19.04),        # overdrive peak just before 1.2 s
    (20.0, 0.0, 0.0),              # done
])
def test_launch_profile_figure_10_3(t, vs, vm):
    got_vs, got_vm = launch_voltages(t, 20.0)
    assert got_vs == pytest.approx(vs, abs=1e-9)
    assert got_vm == pytest.approx(vm, abs=1e-9)


def test_launch_profile_tracks_field_tunable_time():
    assert launch_voltages(30.0 - 2.5, 30.0) == pytest.approx((-6.0, -12.0))
    assert launch_voltages(17.5, 30.0) == pytest.approx((-12.0, -24.0))


def test_deploy_law_figure_10_8_above_threshold():
    # omega 400 rad/s: back emf 19.64 V > 20 A * 0.177 ohm = 3.54 V -> V = 19.64 - 3.54
    assert deploy_voltage(400.0, -20.0, R, KE) == pytest.approx(16.1)
    # the current that voltage gives through the steady motor equation is the set current
    v = deploy_voltage(300.0, -12.0, R, KE)
    assert (v - KE * 300.0) / R == pytest.approx(-12.0)


def test_deploy_law_figure_10_8_clamps_to_zero():
    # omega 50 rad/s: back emf 2.455 V < 3.54 V -> V = 0 (regenerative driver passes -K_e*omega/R)
    assert deploy_voltage(50.0, -20.0, R, KE) == 0.0
    assert deploy_voltage(-100.0, -20.0, R, KE) == 0.0
    # exactly at the threshold the thesis's strict '>' gives zero
    assert deploy_voltage(20.0 * R / KE, -20.0, R, KE) == 0.0


def test_deploy_law_unclamped_holds_a_slow_drum_with_the_set_current():
    # ADAPTIVE's airspeed brake: below 0 V the steady motor equation still gives the set current
    v = deploy_voltage(50.0, -20.0, R, KE, clamp_at_zero=False)
    assert v == pytest.approx(KE * 50.0 - 20.0 * R) and v < 0.0
    assert (v - KE * 50.0) / R == pytest.approx(-20.0)
    assert deploy_voltage(400.0, -20.0, R, KE, clamp_at_zero=False) == pytest.approx(16.1)


def test_stop_ramp_figure_10_12():
    assert stop_voltages(0.0, 16.0, -12.0) == pytest.approx((16.0, -12.0))
    assert stop_voltages(0.75, 16.0, -12.0) == pytest.approx((8.0, -6.0))
    assert stop_voltages(1.2, -24.0, 6.0) == pytest.approx((-4.8, 1.2))
    assert stop_voltages(1.5, 16.0, -12.0) == (0.0, 0.0)
    # the thesis's code returns to Vold after 3 s; ours holds zero
    assert stop_voltages(10.0, 16.0, -12.0) == (0.0, 0.0)


def test_pi_integrates_and_resets():
    pi = PI(1.0, 2.0)
    assert pi.update(1.0, 0.5) == pytest.approx(1.0 + 1.0)
    assert pi.update(1.0, 0.5) == pytest.approx(1.0 + 2.0)
    pi.reset()
    assert pi.integral == 0.0
    assert pi.update(0.0, 0.5) == 0.0


def test_pi_anti_windup_holds_integrator_while_saturated():
    pi = PI(0.0, 10.0, -1.0, 1.0)
    for _ in range(100):
        pi.update(1.0, 0.1)
    assert pi.integral <= 1.0 + 1e-9
    assert pi.update(-0.5, 0.1) < 1.0      # unwinds at once


def test_retrieve_loop_feedforward_and_reset():
    loop = RetrieveCurrentLoop(0.05, 1.0, 24.0)
    # at the set current the output is the steady-state voltage K_e*omega + R*I_set
    v = loop.update(-5.0, -5.0, -300.0, R, KE, 0.02)
    assert v == pytest.approx(KE * -300.0 + R * -5.0)
    # a persistent error (current -3 A, wanted -5 A) drives the voltage further negative
    vs = [loop.update(-5.0, -3.0, -300.0, R, KE, 0.02) for _ in range(50)]
    assert vs[-1] < vs[0] < v
    assert loop.pi.integral < 0
    loop.reset()
    assert loop.pi.integral == 0.0
    assert loop.update(-5.0, -5.0, -300.0, R, KE, 0.02) == pytest.approx(v)


def test_retrieve_loop_converges_on_steady_motor():
    """Closed loop on i = (V_prev - K_e*omega)/R with a one-frame delay and a K_e 10 % off."""
    loop = RetrieveCurrentLoop(0.05, 1.0, 24.0)
    i, v = 0.0, 0.0
    for _ in range(500):
        i = (v - 1.1 * KE * -300.0) / R
        v = loop.update(-5.0, i, -300.0, R, KE, 0.02)
    assert i == pytest.approx(-5.0, abs=0.05)


def test_storage_pi_holds_4_a():
    loop = StorageCurrentLoop(0.1, 2.0, 12.0)
    i, v = 0.0, 0.0
    for _ in range(1000):
        i = (v - 3.0) / 0.4615          # a drum turning with 3 V of back emf
        v = loop.update(-4.0, i, 0.02)
    assert i == pytest.approx(-4.0, abs=0.05)
    assert abs(v) <= 12.0


def test_relay_switches_at_limits_with_hysteresis():
    r = LengthRelay(200.0, 300.0)
    assert r.start(150.0) == PHASE_REEL_OUT
    assert r.update(299.9) == PHASE_REEL_OUT
    assert r.update(300.0) == PHASE_REEL_IN
    assert r.update(250.0) == PHASE_REEL_IN
    assert r.update(200.0) == PHASE_REEL_OUT
    assert r.update(250.0) == PHASE_REEL_OUT
    assert LengthRelay(200.0, 300.0).start(320.0) == PHASE_REEL_IN


def test_pitch_schedule_figure_6_4():
    d, r = math.radians(20), math.radians(1)
    assert pitch_schedule(PHASE_REEL_OUT, d, r) == d
    assert pitch_schedule(PHASE_REEL_IN, d, r) == r


def test_the_adaptive_reel_in_slows_as_the_tether_nears_the_vertical():
    from kite_control.control.adaptive import AdaptivePolicy
    from kite_control.control.glider import GliderInfo
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings()
    a = s.adaptive
    pol = AdaptivePolicy(a, s.winch, s.limits, s.cycle)

    def at(theta_rad, link=True):
        return pol.over_winch_factor(GliderInfo(0.0, link, 100.0 * math.cos(theta_rad), 22.0), 100.0)

    assert at(a.reel_in_angle_full_rad + 0.1) == 1.0
    assert at(a.reel_in_angle_stop_rad - 0.05) == 0.0
    mid = 0.5 * (a.reel_in_angle_full_rad + a.reel_in_angle_stop_rad)
    assert at(mid) == pytest.approx(0.5)
    assert at(0.0, link=False) == 1.0        # no telemetry: the speed loop alone


def test_the_adaptive_reel_out_brakes_harder_as_the_airspeed_falls_toward_the_stall():
    """In a light wind the T = c v^2 law pays out until the apparent wind is below the stall (16 m/s: 15.0 m/s
    at 1.35 m/s): below reel_out_airspeed_mps the brake grows with the deficit, so the drum slows or holds."""
    from kite_control.control.adaptive import AdaptivePolicy
    from kite_control.control.glider import GliderInfo
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings()
    a = s.adaptive
    pol = AdaptivePolicy(a, s.winch, s.limits, s.cycle)
    law = pol.reel_out_current_a(1.35)

    def at(airspeed_mps, link=True):
        return pol.reel_out_current_a(1.35, GliderInfo(0.0, link, 50.0, airspeed_mps))

    assert at(a.reel_out_airspeed_mps + 3.0) == pytest.approx(law)       # enough apparent wind: the law alone
    assert at(a.reel_out_airspeed_mps - 1.0) == pytest.approx(law + a.reel_out_airspeed_gain_a_per_mps)
    assert at(a.reel_out_airspeed_mps - 2.0) == pytest.approx(law + 2.0 * a.reel_out_airspeed_gain_a_per_mps)
    assert at(10.0, link=False) == pytest.approx(law)                   # no telemetry: no airspeed to go by
    assert at(1.0) == pytest.approx(s.limits.main_current_peak_a)        # never past the peak current


def test_the_adaptive_reel_in_pitch_trim_moves_down_no_faster_than_it_can_move_up():
    # the pull right after the brake (here 150 N against a 12 N target) must not wind the pitch to its floor
    from kite_control.control.adaptive import AdaptivePolicy
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings()
    a = s.adaptive
    pol = AdaptivePolicy(a, s.winch, s.limits, s.cycle)
    start = pol.pitch_in_rad
    pol.trim_reel_in_pitch(150.0, None, 1.0)
    down = start - pol.pitch_in_rad
    assert down == pytest.approx(a.pitch_trim_rad_per_n_s * a.retrieve_tension_n)
    pol.pitch_in_rad = start
    pol.trim_reel_in_pitch(0.0, None, 1.0)              # slack: the fastest the trim can raise the pitch
    assert pol.pitch_in_rad - start == pytest.approx(down)
    pol.pitch_in_rad = start
    pol.trim_reel_in_pitch(a.retrieve_tension_n + 5.0, None, 1.0)   # a small excess: proportional, as before
    assert start - pol.pitch_in_rad == pytest.approx(a.pitch_trim_rad_per_n_s * 5.0)


def test_the_adaptive_reel_in_pitch_comes_up_at_once_when_the_tension_falls_below_its_target():
    # a drum at its voltage limit cannot take up a sagging tether: the pitch must come up at once, not by the integral
    from kite_control.control.adaptive import AdaptivePolicy
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings()
    a = s.adaptive
    pol = AdaptivePolicy(a, s.winch, s.limits, s.cycle)
    pol.pitch_in_rad = 0.0
    at_target = pol.trim_reel_in_pitch(a.retrieve_tension_n, None, 0.02)
    pol.pitch_in_rad = 0.0
    sagging = pol.trim_reel_in_pitch(a.retrieve_tension_n - 2.0, None, 0.02)
    assert sagging - at_target == pytest.approx(a.pitch_trim_kp_rad_per_n * 2.0 + a.pitch_trim_rad_per_n_s * 2.0 * 0.02)
    pol.pitch_in_rad = 0.0
    assert pol.trim_reel_in_pitch(0.0, None, 0.02) == s.cycle.pitch_deploy_rad      # slack: up to its ceiling
    integral = a.pitch_trim_rad_per_n_s * a.retrieve_tension_n * 0.02
    pol.pitch_in_rad = 0.0
    above = pol.trim_reel_in_pitch(a.retrieve_tension_n + 5.0, None, 0.02)   # above the target: the integral only
    assert above == pytest.approx(-a.pitch_trim_rad_per_n_s * 5.0 * 0.02)
    off = ControllerSettings().with_values({'adaptive.pitch_trim_kp_rad_per_n': 0.0})
    pol = AdaptivePolicy(off.adaptive, off.winch, off.limits, off.cycle)
    pol.pitch_in_rad = 0.0
    assert pol.trim_reel_in_pitch(0.0, None, 0.02) == pytest.approx(integral)


def test_the_adaptive_reel_in_target_stays_below_what_the_reel_in_current_can_pull():
    # a target above the reel-in current's pull stands the drum still (docs/perf/controller.md, tenth round)
    from kite_control.control.adaptive import AdaptivePolicy
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings().with_values({'adaptive.retrieve_tension_n': 30.0})
    a, w = s.adaptive, s.winch
    pol = AdaptivePolicy(a, w, s.limits, s.cycle)
    pull = w.winch_ratio_per_m * w.k_t_nm_per_a * a.reel_in_current_max_a      # k K_t I, eq 3.24
    assert pol.retrieve_tension_n() == pytest.approx(min(30.0, a.retrieve_tension_share * pull))
    pol.spread.var_n2 = 15.0 ** 2
    assert pol.retrieve_tension_n() == pytest.approx(a.retrieve_tension_share * pull)
    assert pol.retrieve_tension_n() < pull
    low = AdaptivePolicy(ControllerSettings().adaptive, w, s.limits, s.cycle)   # the default 12 N: not capped
    assert low.retrieve_tension_n() == low.s.retrieve_tension_n


def test_the_reel_in_tension_spread_learns_the_swings_after_the_brake_and_keeps_them_across_reel_ins():
    from kite_control.control.tension_spread import SETTLE_S, TensionSpread
    sp, dt = TensionSpread(), 0.02
    for i in range(int(SETTLE_S / dt) - 1):          # the brake's fall from 150 N: not the wind's spread
        sp.update(150.0 - 60.0 * i * dt, dt)
    assert sp.spread_n == 0.0
    for i in range(3000):                             # then +-8 N swings at 2 Hz about 12 N
        sp.update(12.0 + 8.0 * math.sin(2 * math.pi * 2.0 * i * dt), dt)
    assert 8.0 / math.sqrt(2) * 0.8 < sp.spread_n < 8.0 / math.sqrt(2) * 1.2
    learned = sp.spread_n
    sp.start()                                        # the next reel-in starts from what was learned
    assert sp.spread_n == learned
    steady = TensionSpread()
    for _ in range(3000):
        steady.update(12.0, dt)
    assert steady.spread_n == 0.0


def test_the_adaptive_reel_in_target_keeps_a_margin_of_the_tension_spread():
    from kite_control.control.adaptive import AdaptivePolicy
    from kite_control.control.settings import ControllerSettings
    s = ControllerSettings()
    a = s.adaptive
    pol = AdaptivePolicy(a, s.winch, s.limits, s.cycle)
    assert pol.retrieve_tension_n() == a.retrieve_tension_n        # nothing learned: the set-point
    pol.spread.var_n2 = 5.0 ** 2
    assert pol.retrieve_tension_n() == pytest.approx(a.retrieve_tension_n + a.retrieve_margin_sigmas * 5.0)
    start = pol.pitch_in_rad
    pol.trim_reel_in_pitch(a.retrieve_tension_n, None, 0.02)       # at the bare set-point: below the target
    assert pol.pitch_in_rad > start                                # so the pitch comes up
