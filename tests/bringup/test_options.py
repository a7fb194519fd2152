"""kite up's options on a profile (plain Python): recorder first to start and last to stop, the
console port, --mode, --set; and the shipped profiles load and put the driver on the right backend."""
import pytest

from kite_common.yamlfile import ConfigError
from kite_tools.bringup.options import OptionError, apply_options, console_url, parse_set
from kite_tools.bringup.profile import load_profile


def test_shipped_profiles_load_and_the_sim_driver_uses_the_sim_backend():
    sim, field = load_profile('sim'), load_profile('field')
    assert sim.node('winch_driver').parameters['backend'] == 'sim'
    assert field.node('winch_driver').parameters['backend'] == 'phidget'
    for p in (sim, field):
        assert p.shutdown_order[:2] == ['controller', 'winch_driver']
        assert p.node('winch_driver').lifecycle and not p.node('console').required


def test_record_adds_the_recorder_first_up_last_down():
    p = apply_options(load_profile('sim'), record_dir='/tmp/bags')
    assert p.nodes[0].name == 'recorder' and p.node('recorder').parameters['output_dir'] == '/tmp/bags'
    assert p.shutdown_order[:2] == ['controller', 'winch_driver'] and p.shutdown_order[-1] == 'recorder'
    assert not p.node('recorder').required
    assert not load_profile('sim').has('recorder')  # the loaded profile is not changed


def test_console_port_mode_and_set():
    p = apply_options(load_profile('sim'), console_port=18123, mode='auto',
                      sets=['sim.scenario=gusty', 'controller.status_rate_hz=20', 'sim.start_airborne=false'])
    assert p.node('console').parameters['port'] == 18123 and console_url(p) == 'http://localhost:18123/'
    assert p.node('controller').parameters['start_mode'] == 'auto'
    assert p.node('sim').parameters['start_airborne'] is False  # --set comes after --mode
    assert p.node('sim').parameters['scenario'] == 'gusty'
    assert p.node('controller').parameters['status_rate_hz'] == 20
    q = apply_options(load_profile('field'), mode='adaptive')
    assert q.node('controller').parameters['start_mode'] == 'adaptive' and not q.has('sim')


@pytest.mark.parametrize('kwargs, match', [
    (dict(console_port=70000), 'must be 0..65535'),
    (dict(mode='manual'), "one of auto, adaptive"),
    (dict(sets=['nobody.x=1']), "no node 'nobody'"),
    (dict(sets=['sim=1']), 'NODE.PARAMETER=VALUE'),
])
def test_bad_options_are_refused_with_the_reason(kwargs, match):
    with pytest.raises(OptionError, match=match):
        apply_options(load_profile('sim'), **kwargs)


def test_parse_set_reads_yaml_values():
    assert parse_set('a.b=24') == ('a', 'b', 24)
    assert parse_set('a.b=udpin:0.0.0.0:1') == ('a', 'b', 'udpin:0.0.0.0:1')
    assert parse_set('a.b=[x, y]') == ('a', 'b', ['x', 'y'])


def test_the_winch_block_reaches_every_node_and_a_nodes_own_entry_wins(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('winch: {gear_ratio: 2.0}\nnodes:\n'
                    '  - {name: estimator, package: kite_control, executable: estimator}\n'
                    '  - {name: controller, package: kite_control, executable: controller,'
                    ' parameters: {winch.gear_ratio: 3.0}}\n')
    p = apply_options(load_profile(str(path)), sets=['winch.capstan_radius_m=0.022'])
    assert p.parameters_of(p.node('estimator')) == {'winch.gear_ratio': 2.0, 'winch.capstan_radius_m': 0.022}
    assert p.parameters_of(p.node('controller'))['winch.gear_ratio'] == 3.0


def test_a_bad_winch_entry_is_refused_naming_it(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('winch: {gear_ratio: 99.0}\nnodes:\n  - {name: estimator, package: kite_control, executable: x}\n')
    with pytest.raises(ConfigError, match=r"winch.gear_ratio.*99.0 is out of range"):
        load_profile(str(path))
    path.write_text('winch: {gearing: 2}\nnodes:\n  - {name: estimator, package: kite_control, executable: x}\n')
    with pytest.raises(ConfigError, match='winch.gearing.*unknown key'):
        load_profile(str(path))
    ok = tmp_path / 'ok.yaml'
    ok.write_text('nodes:\n  - {name: estimator, package: kite_control, executable: x}\n')
    with pytest.raises(OptionError, match='winch.k_e_vs_per_rad'):
        apply_options(load_profile(str(ok)), sets=['winch.k_e_vs_per_rad=-1'])
