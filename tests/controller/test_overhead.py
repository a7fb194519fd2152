"""AUTO's over-the-winch guard (control/overhead.py): a reel-in that has carried the glider past the winch ends
early, with the reason and LIMIT_OVERHEAD; a reel-in that stays downwind, a noisy height reading, ADAPTIVE and
the guard switched off are left as they were. Plain Python, no rclpy."""
import math

from statefix import state

from kite_control.control import phases as P
from kite_control.control.glider import GliderInfo
from kite_control.control.overhead import OverheadGuard
from kite_control.control.relay import PHASE_REEL_IN, PHASE_REEL_OUT
from kite_control.control.settings import ControllerSettings
from kite_model.contract import LIMIT_OVERHEAD

S = ControllerSettings().with_values({'cycle.cable_min_m': 200.0, 'cycle.cable_max_m': 300.0,
                                      'limits.cable_hard_min_m': 100.0, 'limits.cable_hard_max_m': 450.0})
DT = 0.02
GUARD = S.overhead
HOLD = GUARD.debounce_s + 0.1            # long enough for a condition to count


def g(t, length, theta_rad, airspeed=23.0):
    """Telemetry of a glider at theta_rad from the vertical (either side: h / L is the same)."""
    return GliderInfo(t_s=t, link_ok=True, relative_altitude_m=length * math.cos(theta_rad), airspeed_mps=airspeed,
                      pitch_rad=0.0)


def feed(guard, t, seconds, theta_rad, length=150.0, reeling_in=True):
    """The guard's verdicts at 50 Hz for `seconds` at a fixed angle; (the last verdict, the time reached)."""
    why = None
    for _ in range(int(round(seconds / DT))):
        t += DT
        why = guard.update(t, reeling_in, g(t, length, theta_rad), length, 2.0)
    return why, t


def run(pm, t, seconds, length, theta_rad, speed=-2.0, settings=S):
    for _ in range(int(round(seconds / DT))):
        t += DT
        pm.update(t, state(t=t, length=length, speed=speed, tension=10.0, current=-3.0, settings=settings),
                  g(t, length, theta_rad))
    return t


def reeling_in(mode=P.MODE_AUTO, settings=S):
    """A machine in `mode` that has just turned to reel-in at the relay's maximum, the glider well downwind."""
    pm = P.PhaseMachine(settings)
    t = run(pm, 0.0, 0.1, 310.0, 0.6, speed=0.0, settings=settings)
    assert pm.request_mode(mode)[0]
    t = run(pm, t, 0.5, 310.0, 0.6, settings=settings)
    assert pm.mode == mode and pm.phase == PHASE_REEL_IN
    return pm, t


def test_a_reel_in_ends_only_once_it_has_passed_the_vertical_and_leans_upwind():
    guard, lean = OverheadGuard(GUARD), GUARD.upwind_angle_rad + 0.02
    why, t = feed(guard, 0.0, HOLD, lean)                              # downwind at the start: fine
    assert why is None
    why, t = feed(guard, t, HOLD, GUARD.cross_angle_rad + 0.05)
    why, t = feed(guard, t, HOLD, lean)                                # back downwind, never crossed
    assert why is None
    why, t = feed(guard, t, HOLD, 0.0)                                 # over the winch
    why, t = feed(guard, t, HOLD, -(GUARD.upwind_angle_rad - 0.02))
    assert why is None
    why, t = feed(guard, t, DT, -lean)                                 # leaning upwind: at once
    assert why is not None and 'overhead.upwind_angle_rad' in why and f'{lean:.2f} rad' in why
    why, t = feed(guard, t, 0.1, -lean, reeling_in=False)              # the reel-out forgets the pass
    assert why is None
    why, t = feed(guard, t, HOLD, lean)
    assert why is None


def test_one_noisy_height_reading_decides_nothing():
    guard = OverheadGuard(GUARD)
    _, t = feed(guard, 0.0, HOLD, 0.3)
    _, t = feed(guard, t, 0.1, 0.0)                                    # a few readings as if overhead
    why, t = feed(guard, t, 3.0, 0.3)                                  # still downwind at 0.3 rad
    assert why is None and not guard.crossed


def test_no_telemetry_the_ground_or_a_short_cable_give_no_verdict():
    guard = OverheadGuard(GUARD)
    _, t = feed(guard, 0.0, HOLD, 0.0)
    assert guard.crossed
    assert guard.update(t, True, None, 150.0, 2.0) is None
    assert guard.update(t + 1.0, True, g(t, 1.0, 1.0), 1.0, 2.0) is None             # on the ground
    assert guard.update(t + 2.0, True, g(t, 15.0, 1.0), 15.0, 2.0) is None           # h / L is noise near the winch
    off = OverheadGuard(ControllerSettings().with_values({'overhead.enabled': False}).overhead)
    _, t = feed(off, 0.0, HOLD, 0.0)
    why, _ = feed(off, t, HOLD, 1.0)
    assert why is None


def test_auto_ends_the_reel_in_past_the_winch_and_says_why():
    pm, t = reeling_in()
    t = run(pm, t, 1.0, 280.0, 0.1)                     # toward the vertical: the reel-in goes on
    t = run(pm, t, 1.0, 275.0, 0.0)
    t = run(pm, t, 1.0, 270.0, -0.2)
    assert pm.phase == PHASE_REEL_IN and not pm.limit_flags & LIMIT_OVERHEAD
    t = run(pm, t, HOLD, 268.0, -0.3)                   # leaning upwind: the relay turns early
    assert pm.phase == PHASE_REEL_OUT and pm.mode == P.MODE_AUTO
    assert pm.limit_flags & LIMIT_OVERHEAD
    assert 'past the winch' in pm.reason and 'reel-in ended early' in pm.reason
    assert pm.demand.pitch_setpoint_rad == S.cycle.pitch_deploy_rad
    t = run(pm, t, 2.0, 275.0, -0.3, speed=1.0)         # the reel-out runs to the relay's maximum, flagged
    assert pm.phase == PHASE_REEL_OUT and pm.limit_flags & LIMIT_OVERHEAD
    t = run(pm, t, 0.1, 301.0, 0.3, speed=1.0)
    assert pm.phase == PHASE_REEL_IN and not pm.limit_flags & LIMIT_OVERHEAD
    run(pm, t, HOLD, 290.0, 0.4)                        # a new reel-in downwind: nothing carried over
    assert pm.phase == PHASE_REEL_IN and not pm.limit_flags & LIMIT_OVERHEAD


def test_a_set_point_change_mid_reel_in_keeps_what_the_guard_has_seen():
    pm, t = reeling_in()
    t = run(pm, t, HOLD, 275.0, 0.0)
    pm.set_settings(S.with_values({'cycle.retrieve_current_a': 4.0}))
    run(pm, t, HOLD, 268.0, -0.3)
    assert pm.phase == PHASE_REEL_OUT and pm.limit_flags & LIMIT_OVERHEAD


def test_no_early_turn_with_no_room_for_a_reel_out_but_the_flag_shows():
    pm, t = reeling_in()
    t = run(pm, t, HOLD, 305.0, 0.0)
    run(pm, t, HOLD, 305.0, -0.4)                       # above the relay's maximum: a turn would be turned back
    assert pm.phase == PHASE_REEL_IN and pm.limit_flags & LIMIT_OVERHEAD


def test_the_guard_is_auto_s_alone_and_can_be_switched_off():
    for mode, settings in ((P.MODE_ADAPTIVE, S), (P.MODE_AUTO, S.with_values({'overhead.enabled': False}))):
        pm, t = reeling_in(mode, settings)
        t = run(pm, t, HOLD, 270.0, 0.0, settings=settings)
        run(pm, t, HOLD, 268.0, -0.4, settings=settings)
        assert pm.phase == PHASE_REEL_IN and not pm.limit_flags & LIMIT_OVERHEAD
