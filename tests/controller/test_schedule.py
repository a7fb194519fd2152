"""The gain schedule (kite_control.control.schedule): linear interpolation by the wind, the end values
outside, every point checked against the controller's settings, a dump that loads back to the same values."""
import math

import pytest

from kite_control.control import schedule as S
from kite_control.control.settings import ControllerSettings

DOC = {'mode': 'adaptive', 'points': [
    {'wind_mps': 22.0, 'set': {'adaptive.tension_per_speed2': 8.0, 'adaptive.cable_max_m': 250.0,
                               'adaptive.pitch_deploy_rad': 0.45}},
    {'wind_mps': 25.0, 'set': {'adaptive.tension_per_speed2': 11.0, 'adaptive.cable_max_m': 200.0,
                               'adaptive.pitch_deploy_rad': 0.36}}]}


def test_interpolates_linearly_and_holds_the_end_values():
    s = S.from_mapping(DOC)
    assert s.winds_mps == (22.0, 25.0) and s.mode == 'adaptive'
    assert s.at(22.0)['adaptive.tension_per_speed2'] == 8.0
    mid = s.at(23.5)
    assert mid['adaptive.tension_per_speed2'] == pytest.approx(9.5)
    assert mid['adaptive.cable_max_m'] == pytest.approx(225.0)
    assert s.at(24.0)['adaptive.pitch_deploy_rad'] == pytest.approx(0.45 - 2 / 3 * 0.09)
    assert s.at(10.0) == s.at(22.0) and s.at(40.0) == s.at(25.0)
    assert s.at(math.nan) == s.at(22.0)          # no estimate yet: the first point, never NaN


def test_settings_at_applies_the_values():
    s = S.from_mapping(DOC)
    c = s.settings_at(23.5, ControllerSettings())
    assert c.adaptive.tension_per_speed2 == pytest.approx(9.5)
    assert c.adaptive.reel_in_speed_mps == ControllerSettings().adaptive.reel_in_speed_mps


@pytest.mark.parametrize('points, match', [
    ([], 'points'),
    ([{'wind_mps': 22, 'set': {}}], 'non-empty'),
    ([{'wind_mps': 25, 'set': {'adaptive.cable_max_m': 200}}, {'wind_mps': 22, 'set': {'adaptive.cable_max_m': 220}}],
     'ascend'),
    ([{'wind_mps': 22, 'set': {'adaptive.cable_max_m': 200}},
      {'wind_mps': 25, 'set': {'adaptive.reel_in_speed_mps': 4}}], 'same parameters'),
    ([{'wind_mps': 22, 'set': {'adaptive.no_such': 1.0}}], 'unknown controller setting'),
    ([{'wind_mps': 22, 'set': {'adaptive.reel_in_speed_mps': 99.0}}], 'point 0'),
    ([{'wind_mps': 22, 'set': {'adaptive.reel_in_speed_mps': True}}], 'not a finite number'),
    ([{'wind_mps': 'x', 'set': {'adaptive.reel_in_speed_mps': 4.0}}], 'not a finite number'),
])
def test_malformed_schedules_are_refused_with_the_reason(points, match):
    with pytest.raises(S.ScheduleError, match=match):
        S.from_mapping({'points': points})


def test_dump_loads_back_bit_for_bit(tmp_path):
    s = S.from_mapping(DOC)
    path = tmp_path / 'schedule.yaml'
    S.dump(s, str(path), about={'scenario': 'thesis-6.4c'}, header='a header\nof two lines')
    text = path.read_text()
    assert text.startswith('# a header\n# of two lines\n')
    back = S.load(str(path))
    assert back == s
    with pytest.raises(S.ScheduleError):
        S.load(str(tmp_path / 'missing.yaml'))


class _Machine:
    """The part of a PhaseMachine the follower uses: its phase, ADAPTIVE's wind estimate, set_settings."""

    def __init__(self):
        from types import SimpleNamespace
        self.phase, self.settings, self.rebuilds = 0, ControllerSettings(), 0
        self.adaptive = SimpleNamespace(wind=SimpleNamespace(wind_mps=22.0))

    def set_settings(self, settings):
        self.settings, self.rebuilds = settings, self.rebuilds + 1


def test_the_follower_applies_the_wind_estimates_set_points_at_phase_changes_only():
    pm = _Machine()
    f = S.ScheduleFollower(S.from_mapping(DOC), ControllerSettings())
    assert f.update(pm) and pm.settings.adaptive.tension_per_speed2 == 8.0   # the first step
    pm.adaptive.wind.wind_mps = 23.5
    assert not f.update(pm) and pm.rebuilds == 1          # within a phase: the loops are not rebuilt
    pm.phase = 1
    assert f.update(pm) and pm.settings.adaptive.tension_per_speed2 == pytest.approx(9.5)
    assert f.wind_mps == 23.5 and pm.settings.adaptive.cable_max_m == pytest.approx(225.0)
    pm.phase = 2
    assert not f.update(pm) and pm.rebuilds == 2          # the same values: nothing rebuilt
    f.set_base(pm, ControllerSettings().with_values({'adaptive.reel_in_speed_mps': 4.5}))
    assert pm.settings.adaptive.reel_in_speed_mps == 4.5 and pm.settings.adaptive.tension_per_speed2 == 9.5


def test_the_follower_keeps_flying_when_a_point_breaks_a_relation_of_the_base():
    pm = _Machine()
    doc = {'points': [{'wind_mps': 22.0, 'set': {'cycle.cable_min_m': 150.0}}]}
    base = ControllerSettings().with_values({'cycle.cable_max_m': 140.0, 'cycle.cable_min_m': 100.0})
    f = S.ScheduleFollower(S.from_mapping(doc), base)
    assert not f.update(pm) and f.problem and pm.rebuilds == 0


def test_a_real_phase_machine_takes_the_schedule():
    from kite_control.control.phases import PhaseMachine
    pm = PhaseMachine(ControllerSettings())
    f = S.ScheduleFollower(S.from_mapping(DOC), pm.settings)
    pm.adaptive.wind.wind_mps = 25.0
    assert f.update(pm) and pm.settings.adaptive.cable_max_m == 200.0 and pm.adaptive.wind.wind_mps == 25.0
