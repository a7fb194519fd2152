"""`kite sim`: a short headless run writes the JSON summary, deterministically; bad input is refused."""
import json

from kite_tools.batch import run
from kite_tools.cli.main import main

KEYS = ('mean_mech_power_w', 'mean_elec_power_w', 'efficiency', 'cycles', 'min_tension_n', 'crashed', 'stalled',
        'slack', 'cable_min_m', 'cable_max_m', 'realtime_factor')


def test_kite_sim_writes_summary_json(tmp_path):
    out = tmp_path / 'out.json'
    rc = main(['sim', '--scenario', 'thesis-6.4c', '--duration', '15', '--skip-cycles', '0',
               '--set', 'controller.cycle.cable_max_m=110', '--set', 'estimator=lag', '--json', str(out)])
    assert rc == 0
    s = json.loads(out.read_text())
    for k in KEYS:
        assert k in s, k
    assert s['mode'] == 'auto' and s['final_mode'] == 'AUTO'
    # 15 s from 100 m airborne at 22 m/s: the relay turned at 110 m, so the cable went past it
    assert s['cable_max_m'] >= 110.0 and s['cable_min_m'] <= 101.0
    assert s['realtime_factor'] > 0
    assert 'speed_rms_error_mps' in s and s['speed_rms_error_mps'] < 1.0


def test_batch_is_deterministic_and_modes_differ():
    a = run('thesis-6.4c', 12.0).summary
    b = run('thesis-6.4c', 12.0).summary
    c = run('thesis-6.4c', 12.0, ['controller.mode=adaptive']).summary
    for k in ('min_tension_n', 'cable_max_m', 'speed_rms_error_mps', 'tension_rms_error_n'):
        assert a[k] == b[k], k
    assert c['mode'] == 'adaptive' and c['final_mode'] == 'ADAPTIVE'
    assert c['cable_max_m'] != a['cable_max_m']        # ADAPTIVE reels out at its own speed


def test_kite_sim_refuses_bad_settings(capsys):
    assert main(['sim', '--scenario', 'thesis-6.4c', '--duration', '1', '--set',
                 'controller.cycle.deploy_current_a=99']) == 2
    assert "'cycle.deploy_current_a' = 99.0 is out of range" in capsys.readouterr().err
    assert main(['sim', '--scenario', 'thesis-6.4c', '--duration', '1', '--set', 'controller.mode=fly']) == 2
    assert "controller.mode 'fly'" in capsys.readouterr().err
    assert main(['sim', '--scenario', 'no-such-scenario', '--duration', '1']) == 2
