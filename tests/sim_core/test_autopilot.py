"""The emulated MP2028 holds its pitch set-point wherever the elevator has the authority (thesis 4.3).

Anti-windup by clamping: the integrator stops only while the elevator is saturated and the error would
push it further, so the integral can hold the -0.55..-0.6 rad of trim that a 20 deg reel-out needs.
"""

import pytest

from kite_sim.autopilot import AutopilotGains, surfaces
from kite_sim.pitch_step import pitch_step, reel_out_hold
from kite_sim.scenario import load_scenario

G = AutopilotGains()
TABLE_6_4 = ('thesis-6.2', 'thesis-6.4c', 'thesis-6.5b', 'thesis-6.5e')


def _pitch(sp, pitch, pitch_int, q=0.0):
    return surfaces(G, sp, pitch, 0.0, 0.0, 0.0, q, pitch_int, 0.0)


def test_the_integral_holds_a_trim_deeper_than_the_old_0_3_rad_cap():
    # at zero error the integral alone gives the elevator: -0.58 rad (nose up) is inside the 0.6 rad limit
    elev, _, _, dpi, _ = _pitch(0.35, 0.35, 0.58 / G.pitch_ki)
    assert elev == pytest.approx(-0.58)
    # a small error below the set-point keeps integrating towards more nose-up elevator
    elev, _, _, dpi, _ = _pitch(0.35, 0.345, 0.5 / G.pitch_ki)
    assert -G.surface_limit_rad < elev < -0.5 and dpi == pytest.approx(0.005)


def test_the_integrator_stops_only_while_saturated_and_pushed_further():
    deep = 1.0 / G.pitch_ki                            # integral term alone past the limit
    elev, _, _, dpi, _ = _pitch(0.35, 0.30, deep)      # below the set-point: wants more nose-up
    assert elev == -G.surface_limit_rad and dpi == 0.0
    elev, _, _, dpi, _ = _pitch(0.35, 0.40, deep)      # above it: the error unwinds the integral
    assert dpi == pytest.approx(-0.05)
    elev, _, _, dpi, _ = _pitch(0.0, 0.5, -deep)        # saturated nose-down, pushed further down: held
    assert elev == G.surface_limit_rad and dpi == 0.0


def test_the_gains_are_scenario_keys():
    sc = load_scenario('baseline', ['glider.autopilot.pitch_kp=4.5', 'glider.autopilot.surface_limit_rad=0.5'])
    g = sc.autopilot_gains()
    assert g.pitch_kp == 4.5 and g.surface_limit_rad == 0.5 and g.pitch_ki == G.pitch_ki


@pytest.mark.parametrize('wind_mps', [15, 22, 30, 40])
def test_step_response_on_a_fixed_tether_across_the_airspeed_range(wind_mps):
    r = pitch_step(wind_mps, 5.0, 10.0)
    assert r.rise_time_s < 1.0, r
    assert r.overshoot_pct < 15.0, r
    assert abs(r.error_at_5s_deg) < 0.5, r


@pytest.mark.parametrize('scenario', TABLE_6_4)
def test_pitch_settles_at_the_set_point_in_each_table_6_4_reel_out(scenario):
    """In a steady 20 deg reel-out at the row's conditions the set-point steps to 18 deg and back: from 5 s
    after each step the pitch is within 0.5 deg, except while the elevator is at its limit (no authority)."""
    for hold in reel_out_hold(scenario, (18.0, 20.0)):
        assert not hold.slack, f'{hold}: slack, not a steady reel-out'
        assert hold.max_error_deg <= 0.5, hold
        if scenario != 'thesis-6.2':
            assert hold.saturated_fraction == 0.0, hold
    # 6.2 (gear 3.43, 160 N) reels out at ~1.4 m/s: 20 deg would need more than the full elevator there
    # (trim alpha at -0.6 rad is 15.3 deg; docs/sim.md, "Autopilot")
