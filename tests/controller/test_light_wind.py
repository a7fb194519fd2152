"""ADAPTIVE in light winds, closed loop in the batch runner, with either estimator: where the wind leaves the
glider little airspeed above its 15 m/s stall, the reel-out brakes instead of paying out into the stall."""
import pytest

from kite_tools.batch import run


@pytest.mark.parametrize('estimator', ['kalman', 'lag'])
@pytest.mark.parametrize('scenario,wind_mps', [('thesis-6.4c', 18.0), ('thesis-6.2', 16.0)])
def test_adaptive_does_not_stall_in_a_light_wind(scenario, wind_mps, estimator):
    s = run(scenario, 600.0, [f'wind.speed_mps={wind_mps:g}', 'controller.mode=adaptive',
                              f'estimator={estimator}']).summary
    assert not s['crashed']
    assert s['stall_time_s'] == 0.0, s
    assert s['slack_time_s'] <= 0.5, s
    assert s['mean_elec_power_w'] >= 0.0, s
