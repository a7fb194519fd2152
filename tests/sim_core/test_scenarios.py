"""Scenario files: the shipped set, dotted overrides, and errors that name file, line and key."""
import pickle

import pytest

from kite_common.yamlfile import ConfigError
from kite_model.winch import GEAR_PRESETS
from kite_sim.plant import Plant
from kite_sim.scenario import list_scenarios, load_scenario

THESIS_ROWS = {  # Table 6.4: wind, gear, retrieve A, deploy A, retrieve pitch deg
    'thesis-6.2': (22, 3.43, 5, 20, 1),
    'thesis-6.4c': (22, 2, 3, 25, -3),
    'thesis-6.5b': (20, 2, 5, 20, 1),
    'thesis-6.5e': (25, 2, 5, 25, -5),
}


def test_the_shipped_scenarios_load_and_build_a_plant():
    names = list_scenarios()
    for name in ['baseline', 'gusty', *THESIS_ROWS]:
        assert name in names
        sc = load_scenario(name)
        plant = Plant(sc)
        plant.step(0.1)
        assert plant.t == pytest.approx(0.1)


@pytest.mark.parametrize('name,row', THESIS_ROWS.items())
def test_thesis_rows_carry_their_table_6_4_settings(name, row):
    sc = load_scenario(name)
    wind, gear, retrieve, deploy, pitch = row
    assert sc.get('wind.speed_mps') == wind
    assert sc.winch_params().gear_ratio == pytest.approx(gear, abs=0.01)
    assert sc.controller['cycle']['retrieve_current_a'] == retrieve
    assert sc.controller['cycle']['deploy_current_a'] == deploy
    assert sc.controller['cycle']['pitch_retrieve_deg'] == pitch


def test_required_keys_exist_with_units():
    raw = load_scenario('baseline').raw
    for dotted in ('wind.speed_mps', 'wind.noise_psd', 'wind.ramp_to_mps', 'wind.ramp_duration_s', 'wind.seed',
                   'winch.gear_ratio', 'glider.preset', 'duration_s'):
        node = raw
        for part in dotted.split('.'):
            assert part in node, dotted
            node = node[part]
    assert 'controller' in raw and 'estimator' in raw


def test_dotted_overrides_change_the_plant():
    sc = load_scenario('baseline', ['wind.speed_mps=24', 'winch.gear_ratio=belt', 'wind.noise_psd=[0.1, 0, 0]',
                                    'controller.cycle.deploy_current_a=25', 'controller.new.nested=1'])
    assert sc.get('wind.speed_mps') == 24
    assert sc.winch_params().gear_ratio == pytest.approx(GEAR_PRESETS['belt'])
    assert sc.wind_params().noise_psd == (0.1, 0.0, 0.0)
    assert sc.controller['cycle']['deploy_current_a'] == 25 and sc.controller['new'] == {'nested': 1}
    assert Plant(sc).wind.ned(0.0)[0] != -24.0   # noise on N


def test_wind_ramp():
    sc = load_scenario('baseline', ['wind.ramp_to_mps=30', 'wind.ramp_start_s=10', 'wind.ramp_duration_s=20'])
    w = Plant(sc).wind
    assert w.ned(5.0)[0] == pytest.approx(-22.0)
    assert w.ned(20.0)[0] == pytest.approx(-26.0)
    assert w.ned(40.0)[0] == pytest.approx(-30.0)


@pytest.mark.parametrize('override,words', [
    ('wind.speed_mps=fast', ['wind.speed_mps', 'number']),
    ('wind.speed_mps=99', ['wind.speed_mps', 'out of range']),
    ('wind.sped_mps=3', ['wind.sped_mps', 'unknown key']),
    ('winch.gear_ratio=chian', ['winch.gear_ratio', 'preset']),
    ('wind.noise_psd=[1, 2]', ['wind.noise_psd', '3 numbers']),
    ('nonsense', ['key=value']),
])
def test_bad_overrides_are_refused_naming_the_key(override, words):
    with pytest.raises(ConfigError) as err:
        load_scenario('baseline', [override])
    text = str(err.value)
    assert 'baseline.yaml' in text
    for w in words:
        assert w in text


def test_a_refusal_survives_a_process_pool_whole():
    """A batch run in a worker process (a sweep, a benchmark's pool) sends its ConfigError back pickled."""
    with pytest.raises(ConfigError) as err:
        load_scenario('baseline', ['wind.sped_mps=3'])
    back = pickle.loads(pickle.dumps(err.value))
    assert type(back) is ConfigError and str(back) == str(err.value) and back.key == err.value.key


def test_bad_file_values_name_file_line_and_key(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('duration_s: 60\nwind:\n  speed_mps: 22\n  seed: -4\n')
    with pytest.raises(ConfigError) as err:
        load_scenario(str(bad))
    assert f'{bad}:4' in str(err.value) and 'wind.seed' in str(err.value)
    bad.write_text('wind:\n  speed_mps: 22\nglider:\n  presett: aerosonde\n')
    with pytest.raises(ConfigError) as err:
        load_scenario(str(bad))
    assert f'{bad}:4' in str(err.value) and 'glider.presett' in str(err.value)
    bad.write_text('wind: [1, 2\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_scenario(str(bad))


def test_unknown_scenario_name_lists_the_known_ones():
    with pytest.raises(ConfigError) as err:
        load_scenario('no-such-scenario')
    assert 'baseline' in str(err.value)
