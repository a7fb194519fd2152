"""Node health, greying-out and alarms (plain Python)."""
from kite_control.console.health import HealthBook, recorder_summary


def _diag(name, level='ok', message='fine', values=None):
    return {'name': name, 'level': level, 'message': message, 'values': values or {}}


def by_key(report):
    return {c['key']: c for c in report['components']}


def test_nodes_not_in_graph_are_down_without_alarms():
    h = HealthBook()
    r = h.report(0.0)
    assert all(not c['up'] and c['level'] == 'down' for c in r['components'])
    assert r['alarms'] == []


def test_up_node_with_fresh_diag_and_data_is_ok():
    h = HealthBook(data_stale_s=1.0, diag_stale_s=3.0)
    h.set_graph(['estimator', 'controller'])
    h.note_diag(_diag('/estimator'), 10.0)
    h.note_topic('/winch/state', 10.0)
    r = h.report(10.5)
    assert by_key(r)['estimator']['level'] == 'ok' and by_key(r)['estimator']['up']
    # controller up but silent: stale diagnostics and its status topic never received
    texts = [a['text'] for a in r['alarms']]
    assert any('no diagnostics from controller' in t for t in texts)
    assert any('/controller/status never received' in t for t in texts)


def test_stale_data_error_and_lost_node():
    h = HealthBook(data_stale_s=1.0)
    h.set_graph(['estimator', 'winch_driver'])
    h.note_diag(_diag('estimator'), 0.0)
    h.note_diag(_diag('winch_driver', 'error', 'e-stop latched'), 0.0)
    h.note_topic('/winch/state', 0.0)
    r = h.report(2.0)
    assert {'level': 'error', 'source': 'Estimator', 'text': '/winch/state 2.0 s old'} in r['alarms']
    assert {'level': 'error', 'source': 'Winch driver', 'text': 'e-stop latched'} in r['alarms']
    assert r['alarms'][0]['level'] == 'error'
    h.set_graph([])
    r = h.report(2.5)
    assert by_key(r)['driver']['message'] == 'lost'
    assert any(a['text'] == 'winch_driver is no longer running' for a in r['alarms'])


def test_link_controller_and_battery_alarms():
    h = HealthBook(battery_low_v=21.0)
    h.set_graph(['mavlink_bridge'])
    h.note_diag(_diag('mavlink_bridge'), 0.0)
    h.note_topic('/glider/state', 0.0)
    h.link = {'connected': False, 'heartbeat_age_s': 12.0}
    r = h.report(0.2, winch={'battery_voltage_v': 19.5},
                 controller={'mode_name': 'FAULT', 'reason': 'link lost', 'limits': ['tension low']})
    texts = [a['text'] for a in r['alarms']]
    assert 'no autopilot heartbeat for 12.0 s' in texts
    assert 'FAULT: link lost' in texts and 'tension low' in texts
    assert any('battery 19.5 V' in t for t in texts)


def test_replay_counts_fresh_recorded_data_as_up():
    h = HealthBook()
    h.note_diag(_diag('controller'), 5.0)
    h.note_topic('/controller/status', 5.0)
    assert by_key(h.report(5.5, replay=True))['controller']['up']
    assert not by_key(h.report(5.5, replay=False))['controller']['up']
    assert not by_key(h.report(20.0, replay=True))['controller']['up']


def test_recorder_summary_picks_bag_and_size():
    s = recorder_summary({'bag_path': '/data/run1.mcap', 'size_bytes': '1024', 'recording': 'true'})
    assert s == {'bag': '/data/run1.mcap', 'size': '1024 B', 'recording': True}
    ours = recorder_summary({'bag': 'bags/kite_1', 'file': 'kite_1_0.mcap', 'size_mb': '0.125', 'messages': '9'},
                            'recording 12 topics into kite_1')
    assert ours == {'bag': 'bags/kite_1', 'size': '0.125 MB', 'recording': True}
    assert recorder_summary({}, 'not recording') == {'bag': None, 'size': None, 'recording': False}
