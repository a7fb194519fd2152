"""Each hard limit, alone, on the demand (limits.py)."""
import pytest

from kite_control.control import limits as L
from kite_control.control.settings import ControllerSettings

# pinned so the tests do not move with the defaults
S = ControllerSettings().with_values({'cycle.cable_min_m': 200.0, 'cycle.cable_max_m': 300.0,
                                      'limits.cable_hard_min_m': 100.0,
                                     'limits.cable_hard_max_m': 450.0, 'launch.max_cable_m': 150.0,
                                      'limits.tension_max_n': 0.0})   # the tension cap has its own test
R, KE = S.winch.resistance_ohm, S.winch.k_e_vs_per_rad
PEAK = S.limits.main_current_peak_a - S.limits.main_current_margin_a       # 29 - 3 = 26 A: the set-point under the trip



def limits_of(settings):
    return L.Limits(settings.limits, settings.winch)

def x(length=250.0, omega=0.0, current=0.0, tension=50.0, battery=24.0, flying=True, launch=False):
    return L.LimitInput(length, omega, current, tension, battery, flying, launch)


def test_within_limits_passes_unchanged():
    lim = limits_of(S)
    assert lim.apply(5.0, -3.0, x(omega=150.0)) == (5.0, -3.0, 0)     # K_e*omega 7.4 V: -13.8 A


def test_peak_current_clips_voltage_window():
    lim = limits_of(S)
    # at rest, -24 V would drive -135 A; the peak set-point 26 A (3 A under the driver's 29 A) allows
    # V >= -26*0.177
    assert PEAK == pytest.approx(26.0)
    v, _, flags = lim.apply(-24.0, 0.0, x(omega=0.0))
    assert v == pytest.approx(-26.0 * R)
    assert flags == L.LIMIT_CURRENT_PEAK
    v, _, flags = lim.apply(0.0, 0.0, x(omega=400.0))       # braking: 0 V at 400 rad/s = -111 A
    assert (v - KE * 400.0) / R == pytest.approx(-PEAK)
    assert flags & L.LIMIT_CURRENT_PEAK


def test_tension_cap_lowers_the_current_limit_while_flying_only():
    capped = S.with_values({'limits.tension_max_n': 150.0, 'limits.tension_cap_margin_n': 25.0})
    per_a = capped.winch.winch_ratio_per_m * capped.winch.k_t_nm_per_a      # eq 3.24: N of tension per A
    cap = 125.0 / per_a
    assert cap < PEAK
    lim = limits_of(capped)
    v, _, flags = lim.apply(0.0, 0.0, x(omega=400.0))       # braking at 400 rad/s: the cap, not the peak
    assert (v - KE * 400.0) / R == pytest.approx(-cap)
    assert flags & L.LIMIT_TENSION_HIGH and not flags & L.LIMIT_CURRENT_PEAK
    v, _, flags = lim.apply(0.0, 0.0, x(omega=400.0, flying=False))
    assert (v - KE * 400.0) / R == pytest.approx(-PEAK)
    assert not flags & L.LIMIT_TENSION_HIGH


def test_continuous_current_i2t_lowers_limit_after_overload():
    s = S.with_values({'limits.thermal_time_constant_s': 10.0})
    lim = limits_of(s)
    for _ in range(100):                       # 20 A for 10 s: rms filter above 12.5 A
        lim.observe(-20.0, 0.1)
    assert lim.rms_current_a > 12.5
    v, _, flags = lim.apply(0.0, 0.0, x(omega=400.0))
    # held the margin under the rating, where the driver's own I^2 t trips
    assert S.limits.main_current_cont_margin_a == pytest.approx(1.0)
    assert (v - KE * 400.0) / R == pytest.approx(-11.5)
    assert flags & L.LIMIT_CURRENT_CONT
    for _ in range(300):                       # cools down at zero current
        lim.observe(0.0, 0.1)
    v, _, flags = lim.apply(0.0, 0.0, x(omega=400.0))
    assert flags & L.LIMIT_CURRENT_PEAK and not flags & L.LIMIT_CURRENT_CONT


def test_voltage_limited_to_battery():
    lim = limits_of(S)
    v, vs, flags = lim.apply(23.0, 0.0, x(omega=470.0, battery=21.0))
    assert v == pytest.approx(21.0)
    assert flags == L.LIMIT_VOLTAGE
    _, vs, flags = lim.apply(0.0, -20.0, x())
    assert vs == -12.0 and flags == L.LIMIT_VOLTAGE
    _, vs, flags = lim.apply(0.0, -20.0, x(launch=True))       # launch overdrive allowed
    assert vs == -20.0 and flags == 0


def test_cable_hard_max_brakes_payout():
    lim = limits_of(S)
    v, _, flags = lim.apply(16.0, 0.0, x(length=450.0, omega=400.0))
    assert flags & L.LIMIT_CABLE_MAX
    assert (v - KE * 400.0) / R == pytest.approx(-PEAK)     # strongest braking allowed


def test_cable_hard_min_stops_reel_in_torque():
    lim = limits_of(S)
    v, _, flags = lim.apply(-16.0, 0.0, x(length=100.0, omega=-300.0))
    assert flags & L.LIMIT_CABLE_MIN
    assert v == pytest.approx(KE * -300.0)                  # zero current: no pull


def test_tension_margin_keeps_a_minimum_pull_when_flying():
    lim = limits_of(S)
    i_floor = S.limits.tension_margin_n / (S.winch_ratio_per_m * S.winch.k_t_nm_per_a)
    # a freewheeling demand (V = back emf, no current) at slack tension while winding in: the minimum pull
    v, _, flags = lim.apply(KE * -300.0, 0.0, x(omega=-300.0, tension=0.0))
    assert flags == L.LIMIT_TENSION_LOW
    assert (v - KE * -300.0) / R == pytest.approx(-i_floor)     # winding in slack: keeps pulling
    # a stronger pull passes unchanged, and the flag clears with tension above the margin
    v, _, flags = lim.apply(-16.0, 0.0, x(omega=-300.0, tension=20.0))
    assert v == -16.0 and flags == 0
    # not flying (STOP, LAUNCH): no floor
    v, _, flags = lim.apply(KE * 300.0, 0.0, x(omega=300.0, tension=0.0, flying=False))
    assert v == pytest.approx(KE * 300.0) and flags == 0


def test_the_minimum_pull_follows_the_raw_back_emf_when_the_estimate_lags_a_reversing_drum():
    # a reel-in -> reel-out turn: the estimate still says -300 rad/s, the raw reading (V - R*i) says the glider has
    # slowed the drum to -250 rad/s. At the estimate's emf the "small pull" would drive ~-14 A
    i_floor = S.limits.tension_margin_n / (S.winch_ratio_per_m * S.winch.k_t_nm_per_a)
    lim = limits_of(S)
    emf_raw = KE * -250.0
    lim.observe_raw(0.0, -2.0, emf_raw - 2.0 * R)
    v, _, _ = lim.apply(0.0, 0.0, x(omega=-300.0, tension=150.0))
    assert (v - emf_raw) / R == pytest.approx(-i_floor)
    # the raw reading below the estimate (a drum speeding up inwards) leaves the floor at the estimate's emf: never a
    # stronger pull than the estimate's
    lim = limits_of(S)
    lim.observe_raw(0.0, -2.0, KE * -320.0 - 2.0 * R)
    v, _, _ = lim.apply(0.0, 0.0, x(omega=-300.0, tension=150.0))
    assert (v - KE * -300.0) / R == pytest.approx(-i_floor)


def test_a_drum_paying_out_into_slack_or_in_a_reel_in_is_braked():
    lim = limits_of(S)
    brake = S.limits.slack_brake_current_a
    assert 0.0 < brake < PEAK
    # slack (tension under the margin) and paying out: braked at the slack brake current, not the floor's 0.6 A
    v, _, flags = lim.apply(KE * 300.0, 0.0, x(omega=300.0, tension=0.0))
    assert flags == L.LIMIT_TENSION_LOW
    assert (v - KE * 300.0) / R == pytest.approx(-brake)
    # a reel-in phase: braked while it pays out even with tension (the glider's pull fades within 0.15 s)
    rin = L.LimitInput(250.0, 300.0, 0.0, 80.0, 24.0, True, False, reel_in=True)
    v, _, _ = lim.apply(KE * 300.0 - 5.0 * R, 0.0, rin)
    assert (v - KE * 300.0) / R == pytest.approx(-brake)
    # a stronger brake passes; winding in is not braked; reel-out with tension is not touched
    v, _, _ = lim.apply(KE * 300.0 - 20.0 * R, 0.0, rin)
    assert (v - KE * 300.0) / R == pytest.approx(-20.0)
    assert lim.apply(-16.0, 0.0, L.LimitInput(250.0, -300.0, 0.0, 80.0, 24.0, True, False, reel_in=True))[0] == -16.0
    generating = KE * 300.0 - 10.0 * R
    assert lim.apply(generating, 0.0, x(omega=300.0, tension=80.0))[0] == pytest.approx(generating)
    # the raw back emf says the drum already stopped (the estimate lags): no brake into a reel-in
    lim.observe_raw(0.0, 0.0, 0.0)
    assert lim.apply(KE * 50.0, 0.0, x(omega=50.0, tension=0.0))[0] == pytest.approx(
        KE * 50.0 - R * S.limits.tension_margin_n / (S.winch_ratio_per_m * S.winch.k_t_nm_per_a))
    # off at 0 A
    off = limits_of(S.with_values({'limits.slack_brake_current_a': 0.0}))
    v, _, _ = off.apply(KE * 300.0, 0.0, x(omega=300.0, tension=0.0))
    floor_a = S.limits.tension_margin_n / (S.winch.winch_ratio_per_m * S.winch.k_t_nm_per_a)
    assert (v - KE * 300.0) / R == pytest.approx(-floor_a)


def test_margin_is_a_setting_and_zero_margin_reaches_the_driver_peak():
    lim = limits_of(S.with_values({'limits.main_current_margin_a': 0.0}))
    v, _, _ = lim.apply(-24.0, 0.0, x(omega=0.0))
    assert v / R == pytest.approx(-29.0)
    lim = limits_of(S.with_values({'limits.main_current_margin_a': 8.0}))
    v, _, _ = lim.apply(-24.0, 0.0, x(omega=0.0))
    assert v / R == pytest.approx(-21.0)


def test_current_window_uses_the_speed_predicted_from_the_acceleration():
    """The estimate lags an accelerating drum: the window is centred on the back emf lead_s ahead."""
    lead = S.limits.speed_lead_s
    lim = limits_of(S)
    omega, accel = 150.0, 300.0              # pay-out, speeding up (glider pulling hard)
    inp = L.LimitInput(250.0, omega, -20.0, 120.0, 24.0, True, False, accel)
    v, _, flags = lim.apply(0.0, 0.0, inp)   # 0 V: strong braking
    emf_ahead = KE * (omega + accel * lead)
    assert (v - emf_ahead) / R == pytest.approx(-PEAK)
    assert flags & L.LIMIT_CURRENT_PEAK
    # against the present speed the same command drives more than the set-point, but still under 29 A
    assert (v - KE * omega) / R > -PEAK
    # without an acceleration the window is the plain one
    v0, _, _ = lim.apply(0.0, 0.0, L.LimitInput(250.0, omega, -20.0, 120.0, 24.0, True, False))
    assert (v0 - KE * omega) / R == pytest.approx(-PEAK)


@pytest.mark.parametrize('mode_launch', [True, False])
def test_peak_window_holds_in_launch_and_stop(mode_launch):
    """LAUNCH (-24 V at rest) and STOP (ramping from a reel-out voltage to 0 V on a fast drum) both clip."""
    lim = limits_of(S)
    if mode_launch:
        v, _, flags = lim.apply(-24.0, -24.0, x(omega=0.0, flying=False, launch=True))
        assert v / R == pytest.approx(-PEAK)
    else:
        v, _, flags = lim.apply(0.0, 0.0, x(omega=450.0, flying=False))
        assert (v - KE * 450.0) / R == pytest.approx(-PEAK)
    assert flags & L.LIMIT_CURRENT_PEAK


def test_the_prediction_only_tightens_the_window():
    """A drum the motor itself accelerates (reel-in, no load) must not get a window widened along it: that
    fed a run-away at -30 A in the full graph (measured)."""
    lim = limits_of(S)
    omega, accel = -100.0, -400.0           # reeling in, speeding up under the motor's own pull
    inp = L.LimitInput(250.0, omega, -20.0, 0.0, 24.0, True, False, accel)
    v, _, flags = lim.apply(-24.0, 0.0, inp)
    assert (v - KE * omega) / R == pytest.approx(-PEAK)     # the present speed's window binds, not the predicted
    assert flags & L.LIMIT_CURRENT_PEAK


@pytest.mark.parametrize('accel', [2000.0, -2000.0])
def test_a_wild_predicted_speed_never_forces_current(accel):
    """An unconverged estimate's acceleration (ADAPTIVE's start on the Kalman filter, measured: 24-29 A of
    motoring into a slack drum, then -50 A as it snapped taut): the window keeps zero current allowed at the
    present back emf, the estimate's and, once a raw reading is in, the reading's."""
    omega = 20.0
    for raw in (None, 1.5):
        lim = limits_of(S)
        if raw is not None:
            lim.observe_raw(0.0, 0.0, raw)              # 0 A at 1.5 V applied: the back emf is 1.5 V
        e0 = KE * omega if raw is None else raw
        inp = L.LimitInput(250.0, omega, 0.0, 100.0, 24.0, False, False, accel)
        for law_v in (e0 - 5.0, e0, e0 + 5.0):
            v, _, _ = lim.apply(law_v, 0.0, inp)
            assert (v - e0) * (law_v - e0) >= 0.0 and abs(v - e0) <= abs(law_v - e0) + 1e-12
        assert lim.apply(e0, 0.0, inp)[0] == pytest.approx(e0)   # zero current stays allowed


def test_measured_overcurrent_recentres_the_window_on_the_measured_back_emf():
    """The estimate says 0.75 m/s, the drum runs at 1.0 m/s: 0 V brakes at 27 A, measured. The window then
    also holds around V - R*i (eq 3.25), so the next command lets the current back under the set-point."""
    lim = limits_of(S)
    k = S.winch_ratio_per_m
    omega_est, omega_true = k * 0.75, k * 1.0
    i_meas = (0.0 - KE * omega_true) / R                      # what 0 V does at the true speed
    assert i_meas < -PEAK
    v, _, flags = lim.apply(0.0, 0.0, L.LimitInput(250.0, omega_est, i_meas, 100.0, 24.0, True, False, 0.0, 0.0))
    assert (v - KE * omega_true) / R == pytest.approx(-PEAK)  # at the true speed: back at the set-point
    assert flags & L.LIMIT_CURRENT_PEAK
    # under the set-point the measurement is not used (the estimate's window alone)
    v, _, _ = lim.apply(0.0, 0.0, L.LimitInput(250.0, omega_est, -20.0, 100.0, 24.0, True, False, 0.0, 5.0))
    assert (v - KE * omega_est) / R == pytest.approx(-PEAK)


def test_guard_reclamps_at_once_around_the_raw_back_emf_and_holds_then_lets_go():
    # a slack tether snaps taut in reel-in: the drum drops from -4.4 to -2.9 m/s within a control period while
    # the estimate still says -4.3 m/s; the raw reading (-30 A at -21 V applied) gives the back emf directly
    lim = limits_of(S)
    assert lim.guard(0.0, -21.0) == (-21.0, 0)               # no reading past the set-point: untouched
    lim.observe_raw(0.0, -3.5, -21.0)
    assert lim.guard(0.0, -21.0) == (-21.0, 0)               # a normal reading: untouched
    lim.observe_raw(1.0, -30.0, -21.0)
    emf = -21.0 + R * 30.0                                    # eq 3.25: K_e*omega = V - R*i
    v, flag = lim.guard(1.0, -21.0)
    assert flag == L.LIMIT_CURRENT_PEAK
    assert (v - emf) / R == pytest.approx(-PEAK)             # the command now passes the set-point, not 30 A
    assert lim.guard(1.0, emf - R * 10.0) == (emf - R * 10.0, 0)   # inside the window (10 A): untouched
    lim.observe_raw(1.1, -10.0, v)                           # the current is back, the guard still holds...
    assert lim.guard(1.0 + S.limits.guard_hold_s * 0.9, -30.0)[1] == L.LIMIT_CURRENT_PEAK
    assert lim.guard(1.0 + S.limits.guard_hold_s + 0.01, -30.0) == (-30.0, 0)   # ...for limit_guard_hold_s only


def test_guard_acts_before_the_set_point_when_the_back_emf_runs_towards_it():
    # the reel-in -> reel-out turn (full graph, measured): the glider slows the drum, the back emf rises 35 V/s
    # at -16 V applied; at -20 A the current is 40 ms (a servo frame plus latency) from the set-point
    lim = limits_of(S)
    t, v = 0.0, -16.0
    for k in range(6):                              # 8 ms readings
        t = 0.008 * k
        emf = -13.5 + 35.0 * t
        lim.observe_raw(t, (v - emf) / R, v)
    assert abs((v - emf) / R) < PEAK                # not yet past the set-point...
    v2, flag = lim.guard(t, v)
    assert flag == L.LIMIT_CURRENT_PEAK             # ...but heading there: clamped now
    assert (v2 - (emf + 35.0 * S.limits.guard_lead_s)) / R == pytest.approx(-PEAK)
    lim2 = limits_of(S)                              # a steady 20 A reel-out is left alone
    for k in range(6):
        lim2.observe_raw(0.008 * k, -20.0, -10.0)
    assert lim2.guard(0.04, -10.0) == (-10.0, 0)


def test_guard_sees_a_voltage_step_towards_the_limit_at_the_reading_that_reports_it():
    # a re-arm: the command steps by more than back_emf.STEP_V; that reading's current still belongs to the voltage
    # before the step, so the back emf comes from that one, and the current the new voltage would drive is judged
    lim = limits_of(S)
    lim.observe_raw(0.0, -5.0, -3.0)
    emf = -3.0 + R * 5.0                                      # eq 3.25
    lim.observe_raw(0.008, -5.0, -9.0)                        # 6 V step: at this emf it would drive ~-39 A
    assert abs((-9.0 - emf) / R) > PEAK
    v, flag = lim.guard(0.008, -9.0)
    assert flag == L.LIMIT_CURRENT_PEAK
    assert (v - emf) / R == pytest.approx(-PEAK)              # clamped to the set-point around the true emf
