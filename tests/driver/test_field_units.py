"""The field day's plain parts of the driver: calibration and polarity conversions, the polarity verdict, the
cable-length reference and its store (issue 19, items 3-5)."""
import json
import math
import os

import pytest

from kite_model.phidgets import ratio_from_1122_current, sensor_v_from_1135_voltage
from kite_winch_driver import cable_store, polarity
from kite_winch_driver import calibration as cal
from kite_winch_driver.cable_reference import CableReference, counts_per_m
from kite_winch_driver.jog import JogRequest, JogResult
from kite_winch_driver.safety_settings import CalibrationSettings, JogSettings, PolaritySettings, SafetySettings


def test_calibration_removes_a_zero_offset_and_a_gain_error():
    # a sensor reading 1.03 * i + 0.8 A: zero 0.8, gain 1 / 1.03
    s = SafetySettings(calibration=CalibrationSettings(main_current_zero_a=0.8, main_current_gain=1 / 1.03,
                                                       storage_current_zero_a=-0.5, storage_current_gain=1 / 1.03,
                                                       battery_voltage_gain=0.5))
    for true_a in (-20.0, 0.0, 7.5, 29.0):
        assert cal.main_current_a(s, ratio_from_1122_current(1.03 * true_a + 0.8)) == pytest.approx(true_a)
        assert cal.storage_current_a(s, ratio_from_1122_current(1.03 * true_a - 0.5)) == pytest.approx(true_a)
    assert cal.battery_voltage_v(s, sensor_v_from_1135_voltage(30.0)) == pytest.approx(15.0)
    assert cal.main_current_a(SafetySettings(), ratio_from_1122_current(3.0)) == pytest.approx(3.0)


def test_polarity_flags_negate_a_current_and_mirror_a_pulse():
    s = SafetySettings(polarity=PolaritySettings(main_current_reversed=True, storage_servo_reversed=True))
    assert cal.main_current_a(s, ratio_from_1122_current(4.0)) == pytest.approx(-4.0)
    assert cal.wire_pulses(s, 1625.0, 1600.0) == (1625.0, 1400.0)
    assert cal.mirrored(1500.0, True) == 1500.0


def _result(enc, main, storage=0.0):
    return JogResult(True, 'hold done', encoder_change_counts=enc, main_current_mean_a=main, main_baseline_a=0.0,
                     storage_current_mean_a=storage, storage_baseline_a=0.0)


@pytest.mark.parametrize('enc,main,storage,ok,named', [
    (900, 2.0, 0.0, True, 'pays out'),
    (-900, 2.0, 0.0, False, 'encoder counts down while the drive pays out: set polarity.encoder_reversed'),
    (900, -2.0, 0.0, False, 'polarity.main_current_reversed'),
    (-900, -2.0, 0.0, False, 'polarity.main_servo_reversed'),
    (0, 0.0, 2.0, False, 'S1 and S2 are swapped'),
    (0, 0.0, 0.0, False, 'did not move'),
    (0, 3.0, 0.0, False, 'the encoder did not move'),
    (900, 0.0, 0.0, False, 'main current did not'),
])
def test_the_polarity_verdict_names_the_mismatch_and_its_parameter(enc, main, storage, ok, named):
    passed, why = polarity.verdict(JogRequest(2.0, 0.0, 0.4, True), _result(enc, main, storage), JogSettings())
    assert passed is ok and named in why


def test_a_reel_in_jog_is_judged_with_its_own_sign():
    passed, why = polarity.verdict(JogRequest(-2.0, 0.0, 0.4, True), _result(-900, -2.0), JogSettings())
    assert passed, why


def test_a_failed_check_blocks_arming_until_the_polarity_parameters_change():
    st = polarity.PolarityState()
    assert st.blocks_arming() is None                      # unchecked does not block (kite preflight says so)
    st.judged(False, 'encoder counts down', PolaritySettings())
    assert 'polarity check failed: encoder counts down' in st.blocks_arming()
    st.settings_changed(PolaritySettings())                # the same settings: still failed
    assert st.blocks_arming()
    st.settings_changed(PolaritySettings(encoder_reversed=True))
    assert st.status == 'unchecked' and st.blocks_arming() is None


def test_the_cable_reference_sets_and_keeps_the_length():
    ref = CableReference(3.4286, 0.021, 4096)
    k = counts_per_m(3.4286, 0.021, 4096)
    assert k == pytest.approx(3.4286 / 0.021 * 4096 / (2 * math.pi))       # eq 3.23
    assert math.isnan(ref.length_m()) and ref.count is None
    assert ref.position(5000) == 5000
    ref.set_length(30.0)
    assert ref.length_m() == pytest.approx(30.0, abs=1 / k)
    assert ref.position(5000 + int(k)) - ref.count == 0 and ref.length_m() == pytest.approx(31.0, abs=2 / k)
    before = ref.length_m()
    ref.set_reversed(True)                                 # a new direction: the length stays
    assert ref.length_m() == pytest.approx(before)
    ref.position(ref.raw - int(k))                         # counting down now pays out
    assert ref.length_m() == pytest.approx(before + 1.0, abs=2 / k)
    before = ref.length_m()
    ref.set_geometry(3.3333, 0.021, 4096)                  # a belt day: the length stays, its count changes
    assert ref.length_m() == pytest.approx(before, abs=2 / k)


def test_a_restored_length_is_taken_at_the_first_reading_and_unverified():
    ref = CableReference(3.4286, 0.021, 4096)
    ref.restore(123.4, 'file, saved then')
    assert ref.unverified and ref.count is not None
    ref.position(0)                                        # the 1047 starts again at 0
    assert ref.length_m() == pytest.approx(123.4, abs=1e-3)
    ref.confirm()
    assert not ref.unverified
    ref.restore(10.0, 'again')
    ref.set_length(11.0)                                   # a set is a verified length
    assert not ref.unverified


def test_the_store_saves_atomically_and_the_keeper_saves_on_reasons_and_changes(tmp_path):
    path = str(tmp_path / 'state' / 'cable.json')
    store = cable_store.CableStore(path)
    ref = CableReference(3.4286, 0.021, 4096)
    ref.position(0)
    ref.set_length(42.0)
    keeper = cable_store.CableKeeper(store, period_s=1.0)
    assert keeper.maybe_save(0.0, ref, 'set_cable_length by test')
    assert not keeper.maybe_save(0.5, ref)                 # nothing changed
    ref.position(1000)
    assert not keeper.maybe_save(0.6, ref)                 # changed, but within the period
    assert keeper.maybe_save(1.2, ref) and keeper.maybe_save(1.3, ref, 'controller AUTO phase 1')
    assert store.flush()
    rec = cable_store.load(path)
    assert rec['reason'] == 'controller AUTO phase 1' and rec['count'] == ref.count
    assert rec['length_m'] == pytest.approx(ref.length_m()) and not rec['unverified']
    assert os.listdir(os.path.dirname(path)) == ['cable.json']        # no temporary file left
    store.close()
    with open(path, 'w') as f:
        json.dump({'what': 'else'}, f)
    with pytest.raises(ValueError, match='not a'):
        cable_store.load(path)
    assert cable_store.load(str(tmp_path / 'none.json')) is None
