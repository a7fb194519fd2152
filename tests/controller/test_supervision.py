"""The controller's own detections (control/supervision.py) and the PhaseMachine's reactions to them:
cable break -> FAULT ramped to zero at the retrieve pitch; stall -> reel-in at the retrieve current and
pitch, FAULT holding it if it lasts. Plain Python, no rclpy."""
import pytest
from statefix import state

from kite_control.control import limits as L
from kite_control.control import phases as P
from kite_control.control.glider import GliderInfo
from kite_control.control.relay import PHASE_REEL_IN, PHASE_REEL_OUT
from kite_control.control.settings import ControllerSettings
from kite_control.control.supervision import Supervision

S = ControllerSettings().with_values({'cycle.cable_min_m': 200.0, 'cycle.cable_max_m': 300.0,
                                      'limits.cable_hard_min_m': 100.0,
                                     'limits.cable_hard_max_m': 450.0, 'launch.max_cable_m': 150.0})
DT = 0.02


def g(t, airspeed=25.0, pitch=0.35, alt=80.0):
    return GliderInfo(t_s=t, link_ok=True, relative_altitude_m=alt, airspeed_mps=airspeed, pitch_rad=pitch)


def run(pm, t0, seconds, tension=50.0, speed=2.0, length=250.0, airspeed=25.0, pitch=0.35, current=-20.0):
    """Feed the machine for `seconds` at 50 Hz; returns the last demand and the time reached."""
    t, d = t0, None
    n = int(round(seconds / DT))
    for _ in range(n):
        t += DT
        d = pm.update(t, state(t=t, length=length, speed=speed, tension=tension, current=current, settings=S),
                      g(t, airspeed, pitch))
    return d, t


def auto_machine():
    pm = P.PhaseMachine(S)
    _, t = run(pm, 0.0, 0.1)
    assert pm.request_mode(P.MODE_AUTO)[0]
    _, t = run(pm, t, 0.5)
    assert pm.mode == P.MODE_AUTO and pm.phase == PHASE_REEL_OUT
    return pm, t


# ----- cable break ---------------------------------------------------------------------------------
def test_supervision_cable_break_only_after_the_time():
    sup = Supervision(S)
    low = state(t=0.0, tension=0.0)
    assert sup.update(0.0, low, None, True).cable_break is None
    assert sup.update(S.reactions.cable_break_time_s - 0.1, low, None, True).cable_break is None
    why = sup.update(S.reactions.cable_break_time_s + 0.01, low, None, True).cable_break
    assert why is not None and 'cable break' in why and 'tension_margin_n' in why
    # tension back above the margin for cable_break_reset_s restarts the clock; a noise spike does not
    sup.reset()
    sup.update(0.0, low, None, True)
    sup.update(1.0, state(tension=12.0), None, True)                     # one noisy sample above
    assert sup.update(S.reactions.cable_break_time_s + 0.01, low, None, True).cable_break is not None
    sup.reset()
    sup.update(0.0, low, None, True)
    sup.update(1.0, state(tension=30.0), None, True)
    sup.update(1.0 + S.reactions.cable_break_reset_s + 0.01, state(tension=30.0), None, True)   # really back
    assert sup.update(S.reactions.cable_break_time_s + 0.01, low, None, True).cable_break is None
    t_low = S.reactions.cable_break_time_s + 0.01                                 # the clock restarted here
    assert sup.update(t_low + S.reactions.cable_break_time_s - 0.1, low, None, True).cable_break is None
    assert sup.update(t_low + S.reactions.cable_break_time_s + 0.01, low, None, True).cable_break is not None
    # not flying: nothing
    sup.reset()
    assert sup.update(100.0, low, None, False).cable_break is None
    assert sup.update(100.0 + 2 * S.reactions.cable_break_time_s, low, None, False).cable_break is None


def test_normal_slack_shorter_than_the_time_keeps_cycling():
    pm, t = auto_machine()
    _, t = run(pm, t, S.reactions.cable_break_time_s * 0.8, tension=0.0)     # a long slack at a turn, but shorter
    assert pm.mode == P.MODE_AUTO
    assert pm.limit_flags & L.LIMIT_TENSION_LOW and not pm.limit_flags & L.LIMIT_CABLE_BREAK
    _, t = run(pm, t, S.reactions.cable_break_reset_s + 0.5, tension=40.0)
    _, t = run(pm, t, S.reactions.cable_break_time_s * 0.8, tension=0.0)     # the clock restarted
    assert pm.mode == P.MODE_AUTO


def test_cable_break_faults_ramps_to_zero_at_the_retrieve_pitch():
    pm, t = auto_machine()
    # the tension's mean (cable_break_mean_s) falls below the margin first: then cable_break_time_s
    d, t = run(pm, t, S.reactions.cable_break_time_s + 0.9 * S.reactions.cable_break_mean_s - 0.1, tension=0.0,
               speed=-3.0, current=-2.0)
    assert pm.mode == P.MODE_AUTO
    d, t = run(pm, t, 0.2, tension=0.0, speed=-3.0, current=-2.0)
    assert pm.mode == P.MODE_FAULT
    assert 'cable' in pm.reason and 'ramped to zero' in pm.reason
    assert pm.limit_flags & L.LIMIT_CABLE_BREAK
    v0 = pm._old[0]
    d, t = run(pm, t, 0.74, tension=0.0, speed=-2.0, current=-2.0)     # half-way down Figure 10.12's ramp
    emf = S.winch.k_e_vs_per_rad * S.winch_ratio_per_m * -2.0
    i_lim = S.limits.main_current_peak_a - S.limits.main_current_margin_a
    want = min(max(v0 * 0.5, emf - S.winch.resistance_ohm * i_lim), emf + S.winch.resistance_ohm * i_lim)
    assert d.main_voltage_v == pytest.approx(want, abs=1.0)            # within the limits' current window
    assert v0 < d.main_voltage_v < 0.0
    assert d.pitch_setpoint_rad == pytest.approx(S.cycle.pitch_retrieve_rad)
    d, t = run(pm, t, 1.0, tension=0.0, speed=0.0, current=0.0)
    assert d.main_voltage_v == 0.0 and d.storage_voltage_v == 0.0
    # latched until a person asks for STOP
    assert not pm.request_mode(P.MODE_AUTO)[0]
    assert pm.request_mode(P.MODE_STOP)[0]


def test_cable_break_while_holding_for_a_lost_link_ramps_down():
    pm, t = auto_machine()
    t += DT
    pm.update(t, state(t=t, length=250.0, speed=2.0, tension=50.0, settings=S),
              GliderInfo(t, False, 80.0, 25.0, 0.35))                  # link lost: FAULT holding
    assert pm.mode == P.MODE_FAULT and pm._fault_hold
    for _ in range(int((S.reactions.cable_break_time_s + S.reactions.cable_break_mean_s + 0.2) / DT)):
        t += DT
        pm.update(t, state(t=t, length=250.0, speed=-3.0, tension=0.0, settings=S),
                  GliderInfo(t, False, 80.0, 25.0, 0.35))
    assert not pm._fault_hold and 'then cable break' in pm.reason


# ----- stall ---------------------------------------------------------------------------------------
def test_supervision_stall_needs_low_airspeed_and_the_nose_above_the_set_point():
    sup = Supervision(S)
    sp = 0.35
    # low airspeed with the autopilot holding our pitch: a normal turn, no stall
    for k in range(200):
        v = sup.update(k * DT, None, g(k * DT, airspeed=11.0, pitch=sp + 0.02), True, sp)
    assert not v.stall
    # nose 0.35 rad above the set-point at 11 m/s: stall after the debounce
    sup.reset()
    v = sup.update(0.0, None, g(0.0, 11.0, sp + 0.35), True, sp)
    assert not v.stall
    v = sup.update(S.stall.debounce_s + 0.01, None, g(1.0, 11.0, sp + 0.35), True, sp)
    assert v.stall and v.stall_fault is None
    v = sup.update(S.stall.fault_s + 0.01, None, g(9.0, 11.0, sp + 0.35), True, sp)
    assert v.stall_fault is not None and 'stall' in v.stall_fault
    # recovered only above the threshold plus the margin
    v = sup.update(10.0, None, g(10.0, S.stall.airspeed_mps + 0.5, sp), True, sp)
    assert v.stall
    v = sup.update(10.1, None, g(10.1, S.stall.airspeed_mps + S.stall.recover_margin_mps + 0.5, sp), True, sp)
    assert not v.stall
    # on the ground (before a launch) never
    sup.reset()
    for k in range(600):
        v = sup.update(k * DT, None, g(k * DT, 0.0, 0.6, alt=0.5), True, 0.0)
    assert not v.stall


def test_stall_in_auto_reel_out_turns_to_reel_in_then_faults_holding_the_retrieve_current():
    pm, t = auto_machine()
    stall_pitch = S.cycle.pitch_deploy_rad + 0.4
    _, t = run(pm, t, S.stall.debounce_s + 0.3, airspeed=11.0, pitch=stall_pitch)
    assert pm.mode == P.MODE_AUTO and pm.phase == PHASE_REEL_IN
    assert pm.limit_flags & L.LIMIT_STALL and 'stall' in pm.reason
    d, t = run(pm, t, 0.2, airspeed=11.0, pitch=stall_pitch, speed=1.0, current=-3.0)
    assert d.pitch_setpoint_rad == pytest.approx(S.cycle.pitch_retrieve_rad)
    d, t = run(pm, t, S.stall.fault_s, airspeed=11.0, pitch=stall_pitch, speed=1.0, current=-3.0)
    assert pm.mode == P.MODE_FAULT and 'stall' in pm.reason and pm._fault_hold
    # holding: the retrieve law still pulls (main voltage below the back emf), at the retrieve pitch
    emf = S.winch.k_e_vs_per_rad * S.winch_ratio_per_m * 1.0
    assert d.main_voltage_v < emf
    assert d.pitch_setpoint_rad == pytest.approx(S.cycle.pitch_retrieve_rad)


def test_stall_that_recovers_lets_auto_cycle_on():
    pm, t = auto_machine()
    _, t = run(pm, t, S.stall.debounce_s + 0.3, airspeed=11.0, pitch=S.cycle.pitch_deploy_rad + 0.4)
    assert pm.phase == PHASE_REEL_IN
    _, t = run(pm, t, S.stall.fault_s + 1.0, airspeed=24.0, pitch=S.cycle.pitch_retrieve_rad)
    assert pm.mode == P.MODE_AUTO and not pm.limit_flags & L.LIMIT_STALL
    _, t = run(pm, t, 0.1, length=190.0, speed=-3.0, current=-3.0, pitch=S.cycle.pitch_retrieve_rad)   # relay minimum
    assert pm.phase == PHASE_REEL_OUT


def test_stall_in_deploy_switches_to_retrieve():
    pm = P.PhaseMachine(S)
    _, t = run(pm, 0.0, 0.1)
    assert pm.request_mode(P.MODE_DEPLOY)[0]
    _, t = run(pm, t, S.stall.debounce_s + 0.3, airspeed=11.0, pitch=S.cycle.pitch_deploy_rad + 0.4)
    assert pm.mode == P.MODE_RETRIEVE and 'stall' in pm.reason


def test_cable_break_clock_runs_on_the_mean_tension_not_each_noisy_estimate():
    """AUTO's 3 A reel-in (measured, thesis-6.4c at 20 m/s, Kalman): true tension 7-10 N, estimates scattered
    2-11 N, never 0.5 s in a row above the 5 N margin: no break. A real break (0 N, positive noise) still is."""
    import random
    rng = random.Random(1)
    sup = Supervision(S)
    t = 0.0
    while t < 3 * S.reactions.cable_break_time_s:              # reel-in tension 7.5 N, estimate +-5 N
        t += DT
        assert sup.update(t, state(t=t, tension=max(0.0, 7.5 + rng.uniform(-5.5, 5.5))), None, True).cable_break \
            is None, t
    seen = None
    t_break = t
    while seen is None and t < t_break + 2 * S.reactions.cable_break_time_s:    # a broken cable: |noise| around 0 N
        t += DT
        seen = sup.update(t, state(t=t, tension=abs(rng.gauss(0.0, 2.0))), None, True).cable_break
    assert seen is not None and t - t_break <= S.reactions.cable_break_time_s + S.reactions.cable_break_mean_s + DT
