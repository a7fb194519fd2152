"""The reel-out governor (envelope.py): a pitch ceiling learned from tension and reel-out speed."""
import pytest

from kite_control.control.envelope import Envelope
from kite_control.control.settings import ControllerSettings
from kite_control.estimation.base import StateEstimate
from kite_model.contract import LIMIT_ENVELOPE

S = ControllerSettings()
E = S.envelope
OUT = 20 * 3.14159265 / 180       # the law's reel-out set-point


def est(tension=80.0, speed=1.5, current=-10.0, battery=24.0, valid=True):
    w = S.winch
    return StateEstimate(0.0, 'lag', 150.0, speed, 0.0, speed * w.winch_ratio_per_m, tension, current, 0.0,
                         battery, 0.0, 0.0, tension * speed, 0.0, 0.0, 0.0, valid)


def fly(env, st, seconds, pitch=OUT, dt=0.02):
    out = (pitch, 0)
    for _ in range(int(seconds / dt)):
        out = env.pitch(pitch, OUT, st, dt)
    return out


def test_inside_both_bounds_the_law_passes_untouched():
    env = Envelope(E, S.winch)
    assert fly(env, est(), 10.0) == (OUT, 0)
    assert env.trim_rad == 0.0


def test_high_tension_trims_the_ceiling_down_at_a_bounded_rate_and_says_so():
    env = Envelope(E, S.winch)
    pitch, flags = fly(env, est(tension=1.5 * E.tension_high_n), 3.0)
    assert flags == LIMIT_ENVELOPE
    assert pitch == pytest.approx(OUT + env.trim_rad)
    assert -E.trim_down_rad_per_s * 3.0 <= env.trim_rad < -0.05
    assert 'tension' in env.reason


def test_a_reel_out_faster_than_the_drive_brakes_trims_too():
    env = Envelope(E, S.winch)
    fast = 1.2 * env.drive_speed_mps(est())
    fly(env, est(speed=fast), 3.0)
    assert env.trim_rad < -0.05


def test_the_trim_stops_at_its_floor_and_the_pitch_at_its_minimum():
    env = Envelope(E, S.winch)
    pitch, _ = fly(env, est(tension=5 * E.tension_high_n), 60.0)
    assert env.trim_rad == pytest.approx(E.trim_min_rad)
    assert pitch == pytest.approx(max(E.pitch_min_rad, OUT + E.trim_min_rad))


def test_the_trim_recovers_inside_the_bounds_at_a_bounded_rate_and_never_above_the_law():
    env = Envelope(E, S.winch)
    fly(env, est(tension=1.5 * E.tension_high_n), 3.0)
    fly(env, est(tension=0.5 * E.tension_high_n), 3.0)      # the low-passed excess comes back inside
    trimmed = env.trim_rad
    fly(env, est(tension=0.5 * E.tension_high_n), 5.0)
    assert trimmed < env.trim_rad < 0.0
    assert env.trim_rad - trimmed <= E.trim_recover_rad_per_s * 5.0 + 1e-9
    fly(env, est(tension=0.5 * E.tension_high_n), 600.0)
    assert env.trim_rad == 0.0


def test_a_stale_estimate_or_another_phase_holds_the_trim():
    env = Envelope(E, S.winch)
    fly(env, est(tension=1.5 * E.tension_high_n), 3.0)
    held = env.trim_rad
    for _ in range(100):
        env.pitch(OUT, OUT, None, 0.02)
        env.pitch(OUT, OUT, est(tension=1.5 * E.tension_high_n, valid=False), 0.02)
        assert env.pitch(-0.2, None, est(tension=1.5 * E.tension_high_n), 0.02) == (-0.2, 0)   # reel-in: not ours
    assert env.trim_rad == held


def test_a_pitch_below_the_ceiling_is_the_laws_own():
    env = Envelope(E, S.winch)
    fly(env, est(tension=1.5 * E.tension_high_n), 3.0)
    low = OUT + env.trim_rad - 0.05          # the pitch-up out of a reel-in, still under the ceiling
    assert env.pitch(low, OUT, est(), 0.02) == (low, 0)


def test_ungoverned_it_never_acts():
    """reel_out_pitch None: not a governed reel-out (phases.py decides: envelope.enabled, or ADAPTIVE's bound)."""
    env = Envelope(E, S.winch)
    for _ in range(500):
        assert env.pitch(OUT, None, est(tension=5 * E.tension_high_n), 0.02) == (OUT, 0)
    assert env.trim_rad is None        # nothing learnt


def test_the_first_reel_out_starts_from_the_pitch_the_law_has_and_learns_up_with_margin():
    """In an unknown wind the ceiling starts where the law's pitch is as the first reel-out begins (the
    scenario's glider, or the launch's, may already pull hard); it rises while the ceiling holds and the
    bounds have margin."""
    env = Envelope(E, S.winch)
    start = OUT - 0.1
    assert env.pitch(OUT, OUT, est(), 0.02)[0] == OUT         # from the set-point: nothing held
    env = Envelope(E, S.winch)
    assert env.pitch(start, OUT, est(), 0.02) == (start, 0)
    assert env.trim_rad == pytest.approx(start - OUT, abs=E.trim_recover_rad_per_s * 0.02)
    pitch, _ = fly(env, est(), 1.0)
    assert start < pitch < OUT
    assert fly(env, est(), 20.0)[0] == OUT


def test_the_ceiling_holds_into_the_reel_in_until_the_laws_pitch_comes_below_it():
    """A reel-in that starts by braking at the law's reel-out pitch must not pitch the glider back up into the
    pull the trim was holding down."""
    env = Envelope(E, S.winch)
    fly(env, est(tension=1.5 * E.tension_high_n), 3.0)
    ceiling = OUT + env.trim_rad
    assert env.pitch(OUT, None, est(), 0.02) == (pytest.approx(ceiling), LIMIT_ENVELOPE)
    assert env.pitch(ceiling - 0.01, None, est(), 0.02) == (ceiling - 0.01, 0)     # below it: released
    assert env.pitch(OUT, None, est(), 0.02) == (OUT, 0)                           # and not again


def test_no_recovery_while_the_laws_pitch_is_under_the_ceiling():
    """Below the ceiling the pitch says nothing about the bounds: the trim waits for the ceiling to hold."""
    env = Envelope(E, S.winch)
    fly(env, est(tension=1.5 * E.tension_high_n), 3.0)
    trimmed = env.trim_rad
    fly(env, est(tension=0.5 * E.tension_high_n), 10.0, pitch=OUT + trimmed - 0.05)
    assert env.trim_rad == trimmed
    fly(env, est(tension=0.5 * E.tension_high_n), 2.0)
    assert env.trim_rad > trimmed


def test_an_excess_while_the_pitch_slews_up_brings_the_ceiling_down_from_where_the_pitch_is():
    """The pitch-up out of a reel-in is under the set-point; a pull past the bound then must not wait for the
    trim to come down through the gap."""
    env = Envelope(E, S.winch)
    rising = OUT - 0.15
    pitch, flags = fly(env, est(tension=1.5 * E.tension_high_n), 0.5, pitch=rising)
    assert pitch < rising and flags == LIMIT_ENVELOPE


def test_in_turbulence_the_tension_bound_comes_down_by_the_reel_outs_own_spread():
    """Swings of +-20 N about a mean the current holds: the bound keeps tension_margin_sigmas of them under
    tension_high_n, and the trim acts on a mean that in steady wind it would leave alone."""
    env = Envelope(E, S.winch)
    steady = E.tension_high_n - 10.0
    fly(env, est(tension=steady), 30.0)
    assert env.tension_bound_n() == pytest.approx(E.tension_high_n)
    assert env.trim_rad == 0.0
    for i in range(int(60.0 / 0.02)):
        env.pitch(OUT, OUT, est(tension=steady + (20.0 if i % 2 else -20.0)), 0.02)
    assert env.tension_bound_n() == pytest.approx(E.tension_high_n - E.tension_margin_sigmas * 20.0, abs=1.0)
    assert env.trim_rad < -0.05


def test_the_tension_bound_never_exceeds_adaptives_own_bound():
    """A field engineer who lowers adaptive.tension_max_n to 120 N gets a governor that acts at 120 N, not at
    envelope.tension_high_n's 145 N; at the default 150 N the bound is tension_high_n's."""
    low, default = Envelope(E, S.winch), Envelope(E, S.winch)
    for _ in range(int(5.0 / 0.02)):
        p_low, f_low = low.pitch(OUT, OUT, est(tension=130.0), 0.02, tension_max_n=120.0)
        p_def, f_def = default.pitch(OUT, OUT, est(tension=130.0), 0.02, tension_max_n=150.0)
    assert low.tension_bound_n() == pytest.approx(120.0)
    assert default.tension_bound_n() == pytest.approx(E.tension_high_n)
    assert p_low < OUT and f_low == LIMIT_ENVELOPE
    assert p_def == OUT and f_def == 0
