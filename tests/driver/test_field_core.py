"""The driver core's field-day parts on a hand-made clock and motor (core_rig): the jog through the safety,
the polarity check that blocks arming, the cable-length set, the frame watchdog's neutral (issue 19)."""
import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from core_rig import CoreRig  # noqa: E402

from kite_model.contract import FAULT_COMMAND_STALE, FAULT_NOT_ARMED  # noqa: E402
from kite_winch_driver.jog import JogRequest  # noqa: E402
from kite_winch_driver.safety_settings import PolaritySettings, SafetySettings  # noqa: E402

POLARITY_JOG = JogRequest(2.0, 0.0, 0.4, True, 'test')


def armed_by(rig, t_s=0.3, volts=3.0):
    return rig.run(t_s, lambda t: (volts, 0.0, True))


def test_a_polarity_jog_drives_through_the_safety_and_passes_on_a_right_wiring():
    rig = CoreRig()
    rig.run(0.2)
    r = rig.jog(POLARITY_JOG)
    assert r.success, r.message
    assert 'pays out' in r.message and r.encoder_change_counts > 100 and r.main_current_mean_a > 0.3
    assert rig.core.jogs.polarity.status == 'passed'
    assert rig.backend.writes[-1] == (1500.0, 1500.0) and not rig.core.safety.armed   # left neutral, not armed
    assert max(w[0] for w in rig.backend.writes) > 1510.0                             # it did drive


@pytest.mark.parametrize('flag,named', [('encoder_reversed', 'set polarity.encoder_reversed'),
                                        ('current_reversed', 'set polarity.main_current_reversed'),
                                        ('drive_reversed', 'set polarity.main_servo_reversed'),
                                        ('swapped', 'S1 and S2 are swapped')])
def test_a_wiring_fault_is_named_and_blocks_arming(flag, named):
    rig = CoreRig(**{flag: True})
    rig.run(0.2)
    r = rig.jog(POLARITY_JOG)
    assert not r.success and named in r.message, r.message
    armed_by(rig)
    assert not rig.core.safety.armed and rig.core.safety.faults & FAULT_NOT_ARMED
    assert 'arming refused: polarity check failed' in rig.core.safety.cause
    assert 'polarity check failed' in rig.last_refusal


def test_setting_the_named_parameter_clears_the_block_and_the_next_check_passes():
    rig = CoreRig(encoder_reversed=True)
    rig.run(0.2)
    assert not rig.jog(POLARITY_JOG).success
    s = rig.core.safety.settings
    rig.core.update_settings(SafetySettings(polarity=PolaritySettings(encoder_reversed=True), winch=s.winch))
    assert rig.core.jogs.polarity.status == 'unchecked'
    r = rig.jog(POLARITY_JOG)
    assert r.success, r.message
    armed_by(rig)
    assert rig.core.safety.armed


def test_commands_are_refused_while_a_jog_runs_and_a_jog_is_refused_while_armed_or_moving():
    rig = CoreRig()
    armed_by(rig)
    assert 'the controller is driving the winch (3.0 V)' in rig.core.start_jog(POLARITY_JOG, rig.results.append)
    rig.run(0.02, lambda t: (0.0, 0.0, False))        # STOP: armed at 0 V
    assert 'turns at' in rig.core.start_jog(POLARITY_JOG, rig.results.append)   # still coasting down
    rig.run(2.0)
    assert rig.core.start_jog(JogRequest(9.0, 0.0, 0.4), rig.results.append).startswith('jog refused: 9 V')
    assert 'duration' in rig.core.start_jog(JogRequest(1.0, 0.0, 60.0), rig.results.append)
    assert rig.core.start_jog(JogRequest(1.0, 0.0, 0.5), rig.results.append) is None
    assert 'a jog is running' in rig.core.command(6.0, 0.0, True, 999)
    assert 'another jog' in rig.core.start_jog(POLARITY_JOG, rig.results.append)


def test_a_trip_aborts_a_jog_and_a_locked_capstan_hold_gives_steady_means():
    rig = CoreRig(free=False)                          # the capstan held: the current flows, the encoder is still
    rig.run(0.2)
    r = rig.jog(JogRequest(1.0, 0.0, 1.0, False, 'hold'))   # 5.6 A > 3 A with no encoder event: ENCODER_STALE
    assert not r.success and 'aborted by a trip' in r.message and 'no encoder event' in r.message
    rig.core.rearm('test')
    r = rig.jog(JogRequest(0.25, 1.0, 2.0, False, 'hold'))
    assert r.success and r.readings > 200 and r.encoder_change_counts == 0
    assert r.main_current_mean_a == pytest.approx(0.25 / 0.177, rel=0.05)
    assert r.main_ratio_std < 0.02 and abs(r.drift_main_ratio) < 0.01


def test_set_cable_length_moves_the_reported_count_at_once_and_refuses_while_moving():
    rig = CoreRig()
    rig.run(0.2)
    ok, msg = rig.core.set_cable_length(50.0, False, 2000.0)
    assert ok and 'set to 50.00 m' in msg, msg
    assert rig.core.reference.length_m() == pytest.approx(50.0, abs=1e-3)
    assert rig.core.safety.readings.encoder_position == rig.core.reference.count
    ok, msg = rig.core.set_cable_length(float('nan'), False, 2000.0)
    assert not ok and 'must be a number' in msg
    ok, msg = rig.core.set_cable_length(5000.0, False, 2000.0)
    assert not ok and 'cable.max_length_m' in msg
    armed_by(rig, 0.5)
    ok, msg = rig.core.set_cable_length(10.0, False, 2000.0)
    assert not ok and 'turns at' in msg
    assert rig.core.reference.length_m() > 50.0                                       # paid out from 50 m


def test_the_frame_watchdog_goes_neutral_once_and_the_controller_rearms():
    rig = CoreRig()
    armed_by(rig)
    assert rig.backend.writes[-1][0] > 1550.0
    rig.core.watchdog.kick(rig.clock.t)
    rig.clock.t += 0.15                                 # no frame for 150 ms
    assert rig.core.watchdog.check() == pytest.approx(0.15)
    assert rig.backend.writes[-1] == (1500.0, 1500.0) and rig.core.safety.faults & FAULT_COMMAND_STALE
    assert 'servo frames stopped' in rig.core.safety.cause
    assert rig.core.watchdog.check() is None            # once
    armed_by(rig)                                       # the controller re-arms (COMMAND_STALE clears)
    assert rig.core.safety.armed and rig.backend.writes[-1][0] > 1550.0


def test_a_late_frame_while_not_armed_changes_nothing():
    rig = CoreRig()
    rig.run(0.2)
    rig.core.watchdog.kick(rig.clock.t)
    rig.clock.t += 0.3
    rig.core.watchdog.check()
    assert not rig.core.safety.faults & FAULT_COMMAND_STALE and rig.core.watchdog.stalls == 1
