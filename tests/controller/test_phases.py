"""The phase machine: requests accepted and refused with reasons, clocks, resets, safe reactions."""
import math

import pytest
from statefix import glider, state

from kite_control.control import limits as L
from kite_control.control import phases as P
from kite_control.control.relay import PHASE_REEL_IN, PHASE_REEL_OUT
from kite_control.control.settings import ControllerSettings
from kite_model.contract import LIMIT_ENVELOPE, LIMIT_TENSION_HIGH

# pinned so the tests do not move with the defaults
S = ControllerSettings().with_values({'cycle.cable_min_m': 200.0, 'cycle.cable_max_m': 300.0,
                                      'limits.cable_hard_min_m': 100.0,
                                     'limits.cable_hard_max_m': 450.0, 'launch.max_cable_m': 150.0,
                                     'adaptive.cable_max_m': 0.0,
                                     'envelope.enabled': False, 'limits.tension_max_n': 0.0,
                                     'adaptive.tension_max_n': 0.0})  # own tests


def machine(t=0.0, **kw):
    pm = P.PhaseMachine(S)
    pm.update(t, state(t=t, **kw), glider(t=t))
    return pm


def test_starts_in_stop_and_stop_always_accepted():
    pm = machine()
    assert pm.mode == P.MODE_STOP
    assert pm.request_mode(P.MODE_STOP) == (True, 'already in STOP')


def test_deploy_refused_with_glider_on_ground():
    pm = P.PhaseMachine(S)
    pm.update(0.0, state(), glider(alt=0.3))
    ok, reason = pm.request_mode(P.MODE_DEPLOY)
    assert not ok and 'on the ground' in reason and '0.3 m' in reason
    assert pm.mode == P.MODE_STOP
    assert pm.status()['last_transition_reason'] == reason


def test_launch_refused_when_deployed_past_limit():
    pm = P.PhaseMachine(S)
    pm.update(0.0, state(length=250.0), glider(alt=0.0))
    ok, reason = pm.request_mode(P.MODE_LAUNCH)
    assert not ok and 'launch.max_cable_m' in reason and '250.0 m' in reason


def test_launch_refused_when_airborne_and_from_other_modes():
    pm = P.PhaseMachine(S)
    pm.update(0.0, state(length=140.0), glider(alt=40.0))
    ok, reason = pm.request_mode(P.MODE_LAUNCH)
    assert not ok and 'airborne' in reason
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    ok, reason = pm.request_mode(P.MODE_LAUNCH)
    assert not ok and 'only from STOP' in reason


def test_requests_refused_without_fresh_state_or_link_or_with_driver_fault():
    pm = P.PhaseMachine(S)
    pm.update(0.0, None, glider())
    assert 'no winch state' in pm.request_mode(P.MODE_AUTO)[1]
    pm.update(1.0, state(t=0.0), glider(t=1.0))
    assert 'stale' in pm.request_mode(P.MODE_AUTO)[1]
    pm.update(2.0, state(t=2.0), glider(t=2.0, link=False))
    assert 'no autopilot link' in pm.request_mode(P.MODE_AUTO)[1]
    pm.update(3.0, state(t=3.0), glider(t=3.0), driver_faults=4)
    assert 'fault flags 0x4' in pm.request_mode(P.MODE_AUTO)[1]
    pm.update(4.0, state(t=4.0), glider(t=4.0), driver_faults=256 | 1)      # not-armed / watchdog: ours to clear
    assert pm.request_mode(P.MODE_AUTO)[0]
    assert pm.request_mode(255)[1].endswith('unknown mode 255')
    assert 'not on request' in pm.request_mode(P.MODE_FAULT)[1]


def test_launch_profile_runs_on_mode_clock():
    pm = P.PhaseMachine(S)
    pm.update(100.0, state(t=100.0, length=140.0), glider(t=100.0, alt=0.0))
    assert pm.request_mode(P.MODE_LAUNCH)[0]
    d = pm.update(100.7, state(t=100.7, length=140.0), glider(t=100.7, alt=0.0))
    assert pm.time_in_mode_s == pytest.approx(0.7)
    assert d.storage_voltage_v == pytest.approx(-18.0)        # Figure 10.3 at t = 0.7 s
    # main -11.2 V demanded; the peak-current window at rest clips it (LIMIT_CURRENT_PEAK)
    assert d.main_voltage_v == pytest.approx(-(S.limits.main_current_peak_a - S.limits.main_current_margin_a)
                                             * S.winch.resistance_ohm)
    assert pm.limit_flags & L.LIMIT_CURRENT_PEAK
    d = pm.update(100.1 + 5, state(t=105.1, length=140.0, speed=-5.0), glider(t=105.1, alt=20.0))
    assert d.main_voltage_v == pytest.approx(-24.0) and d.pitch_setpoint_rad == S.launch.pitch_rad


def test_launch_then_auto_when_done():
    pm = P.PhaseMachine(S)
    pm.update(0.0, state(length=140.0), glider(alt=0.0))
    assert pm.request_mode(P.MODE_LAUNCH, after_launch=P.MODE_AUTO)[0]
    pm.update(19.9, state(t=19.9, length=120.0), glider(t=19.9, alt=60.0))
    assert pm.mode == P.MODE_LAUNCH
    pm.update(20.0, state(t=20.0, length=120.0), glider(t=20.0, alt=60.0))
    assert pm.mode == P.MODE_AUTO and pm.phase == PHASE_REEL_OUT
    assert 'launch complete' in pm.reason and pm.time_in_mode_s == 0.0


def test_deploy_uses_figure_10_8_and_stop_ramps_from_last_voltage():
    pm = machine()
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    k = S.winch_ratio_per_m
    d = pm.update(0.02, state(t=0.02, speed=400.0 / k), glider(t=0.02))
    i_set = S.cycle.deploy_current_a
    assert d.main_voltage_v == pytest.approx(0.0491 * 400 - i_set * 0.177)
    assert d.pitch_setpoint_rad == pytest.approx(math.radians(20))
    assert pm.request_mode(P.MODE_STOP)[0]
    v_half = (0.0491 * 400 - i_set * 0.177) / 2
    # the winch slowed to where that voltage drives no current (else the peak limit would clip it)
    d = pm.update(0.02 + 0.75, state(t=0.77, speed=v_half / 0.0491 / k), glider(t=0.77))
    assert d.main_voltage_v == pytest.approx(v_half)
    d = pm.update(2.0, state(t=2.0), glider(t=2.0))
    assert d.main_voltage_v == 0.0 and d.storage_voltage_v == 0.0


def test_integrators_reset_on_every_mode_change():
    pm = machine()
    assert pm.request_mode(P.MODE_RETRIEVE)[0]
    for i in range(1, 30):
        pm.update(i * 0.02, state(t=i * 0.02, speed=-2.0, current=-2.0, storage_current=0.0), glider(t=i * 0.02))
    assert pm.drives.retrieve_loop.pi.integral != 0.0 and pm.drives.storage_loop.pi.integral != 0.0
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    assert pm.drives.retrieve_loop.pi.integral == 0.0 and pm.drives.storage_loop.pi.integral == 0.0
    assert pm.time_in_mode_s == 0.0


def test_auto_relay_switches_and_counts_cycles():
    pm = machine(length=210.0)
    assert pm.request_mode(P.MODE_AUTO)[0]
    assert pm.phase == PHASE_REEL_OUT
    t, length, phases, pitches = 0.0, 210.0, [], []
    for _ in range(3):                       # three synthetic cycles: out at 5 m/s, in at -5 m/s
        for speed in (5.0, -5.0):
            for _ in range(2000):
                t += 0.02
                length += speed * 0.02
                d = pm.update(t, state(t=t, length=length, speed=speed, tension=100 if speed > 0 else 20,
                                       current=-20 if speed > 0 else -5), glider(t=t))
                phases.append(pm.phase)
                pitches.append(d.pitch_setpoint_rad)
                if (speed > 0 and pm.phase == PHASE_REEL_IN) or (speed < 0 and pm.phase == PHASE_REEL_OUT):
                    break
    assert PHASE_REEL_IN in phases
    assert pm.accounting.count == 3                      # each return to reel-out closes a cycle
    c = pm.status()['last_cycle']
    assert c['cable_max_m'] >= 300.0 and c['cable_min_m'] <= 200.0
    assert c['duration_s'] == pytest.approx(40.0, abs=0.2)
    assert c['mech_energy_j'] == pytest.approx(100 * 5 * 20 - 20 * 5 * 20, rel=0.02)
    assert set(pitches) == {S.cycle.pitch_deploy_rad, S.cycle.pitch_retrieve_rad}
    assert len(pm.status()["cycles"]) == 3


def test_stale_estimate_faults_and_ramps():
    pm = machine()
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    k = S.winch_ratio_per_m
    pm.update(0.02, state(t=0.02, speed=400.0 / k), glider(t=0.02))
    v0 = pm.demand.main_voltage_v
    d = pm.update(1.0, state(t=0.02, speed=400.0 / k), glider(t=1.0))
    assert pm.mode == P.MODE_FAULT and 'old' in pm.reason
    assert pm.limit_flags & L.LIMIT_STALE_ESTIMATE
    assert d.main_voltage_v == pytest.approx(v0)                # ramp starts from the last voltage
    d = pm.update(1.75, None, glider(t=1.75))
    assert d.main_voltage_v == pytest.approx(v0 / 2)
    ok, reason = pm.request_mode(P.MODE_AUTO)
    assert not ok and 'request STOP first' in reason
    assert pm.request_mode(P.MODE_STOP)[0]


def test_link_lost_holds_retrieve_current():
    pm = machine()
    assert pm.request_mode(P.MODE_AUTO)[0]
    pm.update(0.02, state(t=0.02, speed=3.0), glider(t=0.02))
    d = pm.update(0.04, state(t=0.04, speed=3.0, current=-5.0), glider(t=0.04, link=False))
    assert pm.mode == P.MODE_FAULT and 'link lost' in pm.reason
    w = S.winch_ratio_per_m * 3.0
    assert d.main_voltage_v == pytest.approx(0.0491 * w - 5 * 0.177)   # retrieve law at -5 A
    assert d.pitch_setpoint_rad == S.cycle.pitch_retrieve_rad
    d = pm.update(0.06, state(t=0.06, speed=3.0), glider(t=0.06), driver_faults=2)   # e-stop on top
    assert 'driver fault' in pm.reason


def test_driver_fault_faults():
    pm = machine()
    assert pm.request_mode(P.MODE_RETRIEVE)[0]
    pm.update(0.02, state(t=0.02), glider(t=0.02), driver_faults=2)
    assert pm.mode == P.MODE_FAULT and '0x2' in pm.reason
    assert pm.limit_flags & L.LIMIT_DRIVER_FAULT


def test_deploy_at_hard_max_switches_to_retrieve_and_retrieve_at_min_stops():
    pm = machine(length=440.0)
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    pm.update(0.02, state(t=0.02, length=450.0, speed=2.0), glider(t=0.02))
    assert pm.mode == P.MODE_RETRIEVE and 'cable_hard_max_m' in pm.reason
    pm.update(0.04, state(t=0.04, length=100.0, speed=-2.0), glider(t=0.04))
    assert pm.mode == P.MODE_STOP and 'cable_hard_min_m' in pm.reason


def test_a_glider_pulling_past_hard_max_is_flown_nose_down_in_any_flying_mode():
    for mode in (P.MODE_AUTO, P.MODE_ADAPTIVE, P.MODE_RETRIEVE):
        pm = machine(length=290.0)
        assert pm.request_mode(mode)[0]
        d = pm.update(0.02, state(t=0.02, length=455.0, speed=1.5), glider(t=0.02))   # reel-in, still paying out
        assert d.pitch_setpoint_rad == pytest.approx(S.limits.cable_overrun_pitch_rad)
        assert 'past limits.cable_hard_max_m 450 m and paying out: nose down' in pm.reason
        assert pm.limit_flags & L.LIMIT_CABLE_MAX
        d = pm.update(0.04, state(t=0.04, length=455.0, speed=-1.0), glider(t=0.04))  # coming back: its own pitch
        assert d.pitch_setpoint_rad > S.limits.cable_overrun_pitch_rad


def test_a_ramped_fault_flies_the_glider_as_a_kite_on_the_stopped_winch():
    pm = machine()
    assert pm.update(0.02, state(t=0.02),
                     glider(t=0.02)).pitch_setpoint_rad == pytest.approx(S.cycle.pitch_retrieve_rad)
    assert pm.request_mode(P.MODE_AUTO)[0]
    pm.update(0.04, state(t=0.04, speed=3.0), glider(t=0.04))
    d = pm.update(0.06, state(t=0.06, speed=3.0), glider(t=0.06), driver_faults=4)    # MAIN_OVERCURRENT
    assert pm.mode == P.MODE_FAULT and 'driver fault' in pm.reason
    assert d.pitch_setpoint_rad == pytest.approx(S.reactions.pitch_hold_rad)
    assert S.reactions.pitch_hold_rad == pytest.approx(math.radians(10.0))
    # on the ground it stays there: the low retrieve pitch, not a kite's
    d = pm.update(0.08, state(t=0.08), glider(t=0.08, alt=0.3), driver_faults=4)
    assert pm.mode == P.MODE_FAULT and d.pitch_setpoint_rad == pytest.approx(S.cycle.pitch_retrieve_rad)


def test_a_raw_reading_past_the_set_point_gives_a_command_between_ticks_and_the_tick_keeps_it():
    R = S.winch.resistance_ohm
    peak = S.limits.main_current_peak_a - S.limits.main_current_margin_a
    pm = machine()
    assert pm.on_raw_reading(0.01, -30.0, 4.0) is None                 # STOP: the guard does not act
    assert pm.request_mode(P.MODE_AUTO)[0]
    sent = pm.update(0.02, state(t=0.02, speed=1.0), glider(t=0.02)).main_voltage_v   # reel-out, Figure 10.8
    assert pm.on_raw_reading(0.03, -20.0, sent) is None               # the current asked for: nothing to send
    v = pm.on_raw_reading(0.04, -30.0, sent)                          # the drum sped up: -30 A at that voltage
    emf = sent + R * 30.0                                             # eq 3.25
    # at once inside the 26 A window around that emf (and its prediction, which only tightens it)
    assert v is not None and v > sent and -peak - 1e-9 <= (v - emf) / R < 0.0
    assert pm.demand.main_voltage_v == v
    assert pm.on_raw_reading(0.045, -30.0, sent) is None              # the same window again: nothing new
    d = pm.update(0.06, state(t=0.06, speed=1.0), glider(t=0.06))     # the tick's own demand stays in the window
    assert (d.main_voltage_v - emf) / R >= -peak - 1e-9
    assert pm.limit_flags & L.LIMIT_CURRENT_PEAK


def test_arm_only_after_accepted_request():
    pm = machine()
    assert not pm.arm_wanted(0.0)
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    assert pm.arm_wanted(0.1) and not pm.arm_wanted(1.0)


def test_adaptive_reel_out_law_is_c_v_squared():
    pm = machine(length=210.0)
    assert pm.request_mode(P.MODE_ADAPTIVE)[0]
    kkt = S.winch_ratio_per_m * S.winch.k_t_nm_per_a
    for i, speed in enumerate([2.0] * 10 + [3.0] * 10):
        t = 0.02 * (i + 1)
        d = pm.update(t, state(t=t, length=220.0, speed=speed), glider(t=t, airspeed=22.0, alt=100.0))
        if i in (9, 19):
            want = S.adaptive.tension_per_speed2 * speed ** 2 / kkt        # |i| = c v^2 / (k K_t)
            assert pm.cycle.now.deploy_current_a == pytest.approx(want)
            omega = S.winch_ratio_per_m * speed                           # and Figure 10.8 makes it
            assert d.main_voltage_v == pytest.approx(0.0491 * omega - 0.177 * want)
    # at rest the law asks for the least current, never zero and never above the peak
    pm.update(1.0, state(t=1.0, length=220.0, speed=0.0), glider(t=1.0))
    assert pm.cycle.now.deploy_current_a == S.adaptive.min_current_a


def test_adaptive_reel_in_brakes_first_then_holds_speed_and_trims_pitch():
    pm = P.PhaseMachine(S)
    pm.update(0.0, state(length=290.0), glider())
    assert pm.request_mode(P.MODE_ADAPTIVE)[0]
    t = 0.02
    pm.update(t, state(t=t, length=301.0, speed=3.0), glider(t=t))      # relay: reel-in
    assert pm.phase == PHASE_REEL_IN
    w = S.winch_ratio_per_m * 3.0
    t += 0.02
    d = pm.update(t, state(t=t, length=301.0, speed=3.0), glider(t=t))
    # braking at the peak set-point (the limits keep main_current_margin_a under the driver's trip)
    peak_set_a = S.limits.main_current_peak_a - S.limits.main_current_margin_a
    assert d.main_voltage_v == pytest.approx(0.0491 * w - 0.177 * peak_set_a)
    # reeling in slower than the target: the speed loop raises the current; high tension lowers the pitch
    pitches, currents = [], []
    for _ in range(100):
        t += 0.02
        pm.update(t, state(t=t, length=250.0, speed=-1.0, tension=40.0), glider(t=t))
        pitches.append(pm.adaptive.pitch_in_rad)
        currents.append(pm.cycle.now.retrieve_current_a)
    assert currents[-1] == S.adaptive.reel_in_current_max_a
    assert pitches[-1] < pitches[0] < S.adaptive.pitch_retrieve_rad
    for _ in range(100):                       # tension below the target: pitch comes back up
        t += 0.02
        pm.update(t, state(t=t, length=250.0, speed=-4.5, tension=2.0), glider(t=t))
    assert pm.adaptive.pitch_in_rad > pitches[-1]


def test_the_adaptive_brake_lowers_the_pitch_to_the_first_reel_in_pitch_whatever_the_trim_learned():
    """A trim wound up by a slack reel-in (11 deg) kept the glider pulling 120 N against the brake's peak
    current: the drum stood still for 700 s, measured. The brake takes the pitch to the lower of the two."""
    pm = P.PhaseMachine(S)
    pm.update(0.0, state(length=290.0), glider())
    assert pm.request_mode(P.MODE_ADAPTIVE)[0]
    pm.adaptive.pitch_in_rad = learned = math.radians(11.0)
    t = 0.02
    for _ in range(400):                       # 8 s of a brake the glider holds at a standstill
        t += 0.02
        d = pm.update(t, state(t=t, length=301.0, speed=0.1, tension=120.0), glider(t=t))
    assert pm.phase == PHASE_REEL_IN and not pm.cycle.reeling_in
    assert d.pitch_setpoint_rad == pytest.approx(S.adaptive.pitch_retrieve_rad)
    assert pm.adaptive.pitch_in_rad == learned   # what the trim learned is the reel-in's, after the brake


def test_adaptive_spoiler_only_in_its_reel_in_after_the_brake():
    pm = P.PhaseMachine(S)
    overhead = glider(alt=249.0, airspeed=30.0)           # tether near the vertical: the law asks for all of it
    pm.update(0.0, state(length=290.0), overhead)
    assert pm.request_mode(P.MODE_ADAPTIVE)[0]
    t = 0.02
    d = pm.update(t, state(t=t, length=301.0, speed=3.0), overhead)      # relay: reel-in, still braking
    assert pm.phase == PHASE_REEL_IN and d.spoiler == 0.0
    for _ in range(50):                                   # reeling in: out at its slew rate
        t += 0.02
        d = pm.update(t, state(t=t, length=250.0, speed=-4.0, tension=12.0), overhead)
    assert d.spoiler == pytest.approx(50 * 0.02 * S.spoiler.rate_per_s)
    assert pm.status()['spoiler'] == d.spoiler
    out = d.spoiler
    t += 0.02
    d = pm.update(t, state(t=t, length=190.0, speed=-4.0), overhead)     # relay: reel-out, retracting
    assert pm.phase == PHASE_REEL_OUT and d.spoiler < out
    pm = P.PhaseMachine(S)                                # AUTO, the thesis's cycle: never
    pm.update(0.0, state(length=290.0), overhead)
    assert pm.request_mode(P.MODE_AUTO)[0]
    for i in range(60):
        t = 0.02 * (i + 1)
        d = pm.update(t, state(t=t, length=301.0 if i < 2 else 250.0, speed=-4.0, tension=12.0), overhead)
    assert pm.phase == PHASE_REEL_IN and d.spoiler == 0.0


def test_adaptive_spoiler_retracts_when_the_estimate_goes_stale():
    pm = P.PhaseMachine(S)
    overhead = glider(alt=249.0, airspeed=30.0)
    pm.update(0.0, state(length=290.0), overhead)
    assert pm.request_mode(P.MODE_ADAPTIVE)[0]
    t = 0.02
    pm.update(t, state(t=t, length=301.0, speed=3.0), overhead)
    for _ in range(100):
        t += 0.02
        d = pm.update(t, state(t=t, length=250.0, speed=-4.0, tension=12.0), overhead)
    assert d.spoiler > 0.3
    last = state(t=t, length=250.0, speed=-4.0, tension=12.0)
    while pm.mode != P.MODE_FAULT:                        # no new estimate: FAULT after estimate_timeout_s
        t += 0.02
        d = pm.update(t, last, glider(t=t, alt=249.0, airspeed=30.0))
        assert t - last.t_s < S.reactions.estimate_timeout_s + 0.1
    out = d.spoiler
    t += 0.02
    d = pm.update(t, last, glider(t=t, alt=249.0, airspeed=30.0))
    assert d.spoiler == pytest.approx(out - 0.02 * S.spoiler.rate_per_s)   # retracting at its rate
    for _ in range(200):
        t += 0.02
        d = pm.update(t, last, glider(t=t, alt=249.0, airspeed=30.0))
    assert d.spoiler == 0.0


def test_adaptive_relay_reels_out_to_its_own_length_auto_to_cable_max():
    s = S.with_values({'adaptive.cable_max_m': 260.0})
    for mode, phase, reported in ((P.MODE_ADAPTIVE, PHASE_REEL_IN, 260.0), (P.MODE_AUTO, PHASE_REEL_OUT, 300.0)):
        pm = P.PhaseMachine(s)
        pm.update(0.0, state(length=220.0), glider())
        assert pm.request_mode(mode)[0] and pm.phase == PHASE_REEL_OUT
        pm.update(0.02, state(t=0.02, length=270.0, speed=2.0), glider(t=0.02))
        assert pm.phase == phase and pm.status()['cable_max_m'] == reported
    with pytest.raises(ValueError, match='adaptive.cable_max_m 460 must be above cycle.cable_min_m 200 and not exceed '
                                         'limits.cable_hard_max_m 450'):
        S.with_values({'adaptive.cable_max_m': 460.0})


def test_adaptive_pitch_is_slew_limited():
    pm = machine(length=210.0)
    assert pm.request_mode(P.MODE_ADAPTIVE)[0]
    d = pm.update(0.02, state(t=0.02, length=220.0, speed=1.0), glider(t=0.02))   # reel-out, glider at 0 rad
    step = S.adaptive.pitch_rate_rad_per_s * 0.02
    assert d.pitch_setpoint_rad == pytest.approx(step)           # from the glider's own pitch toward 27 deg
    for i in range(2, 12):
        d = pm.update(0.02 * i, state(t=0.02 * i, length=220.0, speed=1.0), glider(t=0.02 * i))
    assert d.pitch_setpoint_rad == pytest.approx(11 * step)


def test_adaptive_pitch_comes_down_when_airspeed_is_low():
    slow = P.PhaseMachine(S)
    fast = P.PhaseMachine(S)
    for pm, va in ((slow, 16.0), (fast, 25.0)):
        pm.update(0.0, state(t=0.0, length=220.0), glider(t=0.0, airspeed=va))
        assert pm.request_mode(P.MODE_ADAPTIVE)[0]
        for i in range(1, 400):        # 8 s: the slew has arrived
            d = pm.update(0.02 * i, state(t=0.02 * i, length=220.0, speed=1.0), glider(t=0.02 * i, airspeed=va))
        pm.last = d
    guard = S.adaptive.airspeed_gain_rad_per_mps * (S.adaptive.min_airspeed_mps - 16.0)
    assert fast.last.pitch_setpoint_rad == pytest.approx(S.adaptive.pitch_deploy_rad)
    assert slow.last.pitch_setpoint_rad == pytest.approx(S.adaptive.pitch_deploy_rad - guard)
    assert slow.limit_flags & P.L.LIMIT_AIRSPEED_LOW and not fast.limit_flags & P.L.LIMIT_AIRSPEED_LOW
    # and the reel-out brakes harder (more current, a lower voltage at the same drum speed: Figure 10.8)
    assert slow.last.main_voltage_v < fast.last.main_voltage_v - 0.1


def test_settings_refuse_bad_values_with_reason():
    with pytest.raises(ValueError, match='cycle.cable_min_m 300 must be below cycle.cable_max_m 200'):
        S.with_values({'cycle.cable_min_m': 300.0, 'cycle.cable_max_m': 200.0})
    with pytest.raises(ValueError, match="'cycle.deploy_current_a' = 99.0 is out of range"):
        S.with_values({'cycle.deploy_current_a': 99})
    with pytest.raises(ValueError, match="unknown controller setting 'bogus'"):
        S.with_values({'bogus': 1})
    assert S.with_values({'cycle.pitch_retrieve_deg': -3}).cycle.pitch_retrieve_rad == pytest.approx(math.radians(-3))


def _reel_out_past_the_drive(settings, mode, seconds=2.0):
    """A reel-out with the drum past the speed the drive brakes at and 200 N on the tether: (pitch, limits)."""
    pm = P.PhaseMachine(settings)
    pm.update(0.0, state(length=220.0), glider())
    assert pm.request_mode(mode)[0]
    fast = 1.2 * pm.envelope.drive_speed_mps(state(current=-26.0))
    t, d = 0.0, None
    for _ in range(int(seconds / 0.02)):
        t += 0.02
        d = pm.update(t, state(t=t, length=220.0, speed=fast, current=-26.0, tension=200.0),
                      glider(t=t, airspeed=28.0, alt=100.0))
    assert pm.phase == PHASE_REEL_OUT
    return d.pitch_setpoint_rad, pm.limit_flags


def test_adaptive_flies_inside_table_7_5_by_default_and_auto_only_when_asked():
    """ADAPTIVE governs its reel-out at adaptive.tension_max_n (150 N) whatever envelope.enabled says: a
    drum past the drive's braking speed with 200 N on the tether brings its pitch down; AUTO keeps the
    thesis's pitch unless envelope.enabled."""
    gov = S.with_values({'adaptive.tension_max_n': 150.0})
    pitch, flags = _reel_out_past_the_drive(gov, P.MODE_ADAPTIVE)
    _, ungoverned_flags = _reel_out_past_the_drive(S, P.MODE_ADAPTIVE)
    assert flags & LIMIT_ENVELOPE and not ungoverned_flags & LIMIT_ENVELOPE
    assert pitch < gov.adaptive.pitch_deploy_rad - 0.1
    auto_pitch, auto_flags = _reel_out_past_the_drive(gov, P.MODE_AUTO)
    assert auto_pitch == pytest.approx(gov.cycle.pitch_deploy_rad) and not auto_flags & LIMIT_ENVELOPE
    _, asked = _reel_out_past_the_drive(gov.with_values({'envelope.enabled': True}), P.MODE_AUTO)
    assert asked & LIMIT_ENVELOPE


def test_adaptive_caps_its_current_at_the_steady_tension_under_its_bound():
    """eq 3.24: with adaptive.tension_max_n the main current stays under (150 - margin) / (k K_t)."""
    gov = S.with_values({'adaptive.tension_max_n': 150.0})
    _, flags = _reel_out_past_the_drive(gov, P.MODE_ADAPTIVE)
    cap_a = (150.0 - gov.limits.tension_cap_margin_n) / gov.winch.tension_per_amp_n_per_a
    assert cap_a < gov.limits.main_current_peak_a       # the cap binds before the peak window on this gear
    assert flags & LIMIT_TENSION_HIGH
    _, auto_flags = _reel_out_past_the_drive(gov, P.MODE_AUTO)
    assert not auto_flags & LIMIT_TENSION_HIGH


def test_adaptive_holds_a_slow_reel_out_when_the_airspeed_is_near_the_stall():
    """At 0.3 m/s of pay-out the airspeed brake's current needs a voltage below 0 (the back emf is below R|i|),
    where Figure 10.8 clamps at 0 V and the drum pays on into the stall: V = K_e omega - R|i| holds it. With
    airspeed to spare, the law's small current at a positive voltage."""
    out = {}
    for va in (14.0, 25.0):
        pm = P.PhaseMachine(S)
        pm.update(0.0, state(t=0.0, length=220.0), glider(t=0.0, airspeed=va))
        assert pm.request_mode(P.MODE_ADAPTIVE)[0]
        for i in range(1, 50):
            d = pm.update(0.02 * i, state(t=0.02 * i, length=220.0, speed=0.3), glider(t=0.02 * i, airspeed=va))
        assert pm.phase == PHASE_REEL_OUT
        out[va] = d.main_voltage_v
    assert out[14.0] < -0.2
    assert out[25.0] > 0.5


def test_adaptive_keeps_the_turn_tension_while_the_drum_still_reels_in_after_the_switch():
    """Reel-out, the drum still reeling in at 1.5 m/s: the drive pulls adaptive.turn_tension_n's worth of current
    (eq 3.24) until the glider reverses it. At no torque (0) only the tension floor's 5 N is left, and in the
    robustness matrix the tension dipped below Table 7.5's 5 N at that moment while the pitch came up."""
    pulls = {}
    for turn_n in (0.0, 12.0):
        s = S.with_values({'adaptive.turn_tension_n': turn_n})
        w = s.winch
        pm = P.PhaseMachine(s)
        pm.update(0.0, state(t=0.0, length=220.0, settings=s), glider(t=0.0))
        assert pm.request_mode(P.MODE_ADAPTIVE)[0]
        for i in range(1, 5):
            st = state(t=0.02 * i, length=220.0, speed=-1.5, tension=20.0, settings=s)
            d = pm.update(0.02 * i, st, glider(t=0.02 * i))
        assert pm.phase == PHASE_REEL_OUT
        emf = w.k_e_vs_per_rad * st.motor_speed_radps
        pulls[turn_n] = (emf - d.main_voltage_v) / w.resistance_ohm * w.tension_per_amp_n_per_a   # N, eq 3.24-3.25
    assert pulls[12.0] == pytest.approx(12.0, rel=0.02)
    assert pulls[0.0] == pytest.approx(s.limits.tension_margin_n, rel=0.02)
