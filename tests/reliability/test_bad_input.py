"""Bad input is refused with a reason that names what was wrong, and nothing falls over:
every node's parameters (out of range, wrong type) over rcl_interfaces/SetParameters; malformed
profiles and scenarios; corrupt, truncated and foreign files given to kite replay/report/identify.
(MAVLink fuzz: tests/bridge/test_fuzz.py; console HTTP/WebSocket without the token or malformed:
tests/console/test_server.py, test_auth.py — the rows of docs/reliability.md point at them.)"""
import os
import subprocess
import time

import pytest
from rel_results import record

from helpers.procs import free_udp_port, kite_cli, start_node

pytestmark = pytest.mark.integration

# node -> (package, parameter with a range, a value outside it)
PARAMS = {
    'sim': ('kite_sim', 'late_threshold_s', 5.0),
    'winch_driver': ('kite_winch_driver', 'watchdog_timeout_s', 5.0),
    'estimator': ('kite_control', 'winch.gear_ratio', 500.0),
    'controller': ('kite_control', 'status_rate_hz', 1000.0),
    'mavlink_bridge': ('kite_control', 'heartbeat_timeout_s', 99.0),
    'recorder': ('kite_control', 'flush_period_s', 5.0),
    'console': ('kite_control', 'data_stale_s', 100.0),
}



def test_every_node_refuses_bad_parameters_and_stays_up(tmp_path):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    from helpers.ros import Watcher
    port = free_udp_port()
    extra = {'sim': ['-p', f'mavlink_url:=udpout:127.0.0.1:{port}'],
             'mavlink_bridge': ['-p', f'fcu_url:=udpin:127.0.0.1:{port}'],
             'recorder': ['-p', f'output_dir:={tmp_path}', '-p', 'nice:=0'],
             'console': ['-p', 'port:=0']}
    procs = {n: start_node(pkg, n, *extra.get(n, [])) for n, (pkg, _, _) in PARAMS.items()}
    w = Watcher('bad_param_watcher')
    rows = []
    try:
        for node, (_, name, bad) in PARAMS.items():
            assert w.wait_for_node(node, 60.0), (node, procs[node].output()[-2000:])
            before = w.call(GetParameters, f'/{node}/get_parameters', GetParameters.Request(names=[name]), 20.0)
            old = before.values[0].double_value
            for label, value in (('out of range', ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                  double_value=bad)),
                                 ('wrong type', ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                string_value='fast'))):
                t0 = time.monotonic()
                res = w.call(SetParameters, f'/{node}/set_parameters',
                             SetParameters.Request(parameters=[Parameter(name=name, value=value)]), 20.0)
                ms = (time.monotonic() - t0) * 1e3
                r = res.results[0]
                assert not r.successful, (node, name, label)
                assert name in r.reason or 'type' in r.reason.lower(), (node, r.reason)
                if label == 'out of range':
                    assert str(bad) in r.reason or 'range' in r.reason, (node, r.reason)
                rows.append((node, name, label, r.reason, round(ms, 1)))
            after = w.call(GetParameters, f'/{node}/get_parameters', GetParameters.Request(names=[name]), 20.0)
            assert after.values[0].double_value == old, node
            assert procs[node].alive(), procs[node].output()[-2000:]
    finally:
        w.close()
        for p in procs.values():
            p.stop()
    for node, name, label, reason, ms in rows:
        record(f'parameter {label}: {node}.{name}', reaction=f'refused: {reason}', reaction_ms=ms,
               node_alive=True)


# a "billion laughs": each level repeats the one before nine times (six levels: 9**6 = 531,441 strings)
BOMB = 'a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n' + ''.join(
    f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]\n" for i in range(1, 7))
DEEP = 'wind: ' + '[' * 3000 + ']' * 3000 + '\n'   # 3,000 levels: PyYAML's composer recursed until RecursionError


@pytest.mark.parametrize('kind,text,expect', [
    ('profile', 'nodes:\n  - name: sim\n    package: kite_sim\n    parameters: [1, 2\n', ':5: not valid YAML'),
    ('profile', 'nodes:\n  - name: sim\n    packag: kite_sim\n', ":3: key 'nodes.0.packag'"),
    ('scenario', 'wind:\n  speed_mps: fast\n', ":2: key 'wind.speed_mps'"),
    ('scenario', 'wind:\n  speed_mps: 500\n', ":2: key 'wind.speed_mps'"),
    ('scenario', 'wind: [1,\n', ':'),
    ('profile', BOMB, ":5: aliases expand to more than 10000 nodes (at '*a3')"),
    ('scenario', BOMB, ":5: aliases expand to more than 10000 nodes (at '*a3')"),
    ('profile', DEEP, ':1: nested deeper than 64 levels'),
    ('scenario', DEEP, ':1: nested deeper than 64 levels'),
    ('scenario', 'wind: &w {speed_mps: [*w]}\n', ":1: recursive alias '*w'"),
])
def test_malformed_yaml_names_file_line_and_key(tmp_path, kind, text, expect):
    path = tmp_path / f'bad_{kind}.yaml'
    path.write_text(text)
    from kite_common.yamlfile import ConfigError
    from kite_sim.scenario import load_scenario
    from kite_tools.bringup.profile import load_profile
    t0 = time.monotonic()
    with pytest.raises(ConfigError) as e:  # the loader itself: refused at once
        (load_profile if kind == 'profile' else load_scenario)(str(path))
    refused_s = time.monotonic() - t0
    out = str(e.value)
    if kind == 'profile':  # and as the operator meets it: kite up says so, no traceback
        p = subprocess.run([kite_cli(), 'up', '--profile', str(path), '--headless'], capture_output=True, text=True,
                           timeout=60)
        out = p.stdout + p.stderr
        assert p.returncode != 0 and 'Traceback' not in out
    assert str(path) + expect in out, out
    assert refused_s < 1.0, refused_s
    record(f'malformed {kind}: {text.splitlines()[-1].strip()[:60]}', reaction=out.strip().splitlines()[-1][:200],
           reaction_ms=round(refused_s * 1e3, 1))


LABELS = ['foreign (PNG header)', 'empty', 'text', 'truncated to 40 bytes', 'truncated to half',
          'corrupt chunk (32 bytes flipped)']
DAMAGED = ('truncated to half', 'corrupt chunk (32 bytes flipped)')   # a readable part before the damage


def _first_chunk(data: bytes):
    """(start, end) of the first Chunk record's content: MCAP records are opcode (1 byte), length (u64 LE)."""
    pos = 8
    while pos + 9 <= len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], 'little')
        if op == 0x06:
            return pos + 9, pos + 9 + length
        pos += 9 + length
    raise AssertionError('no chunk in the bag')


def _bad_file(tmp_path, label: str) -> str:
    data = open(_small_bag(tmp_path), 'rb').read()
    if label == 'corrupt chunk (32 bytes flipped)':
        start, end = _first_chunk(data)
        mid = (start + end) // 2
        content = bytearray(data)
        for i in range(mid, mid + 32):
            content[i] ^= 0xFF
        content = bytes(content)
    else:
        content = {'foreign (PNG header)': b'\x89PNG\r\n\x1a\n' + b'\0' * 100, 'empty': b'',
                   'text': b'this is not a bag\n', 'truncated to 40 bytes': data[:40],
                   'truncated to half': data[:len(data) // 2]}[label]
    p = tmp_path / (''.join(c if c.isalnum() else '_' for c in label) + '.mcap')
    p.write_bytes(content)
    return str(p)


def _small_bag(tmp_path) -> str:
    """A real bag from kite's writer (a few WinchState messages), to damage."""
    from rclpy.serialization import serialize_message

    from kite_control.bag.mcap_writer import BagWriter
    from kite_control.bag.storage import TopicInfo
    from kite_interfaces.msg import WinchState
    folder = tmp_path / 'good'
    w = BagWriter(str(folder))
    w.create_topic(TopicInfo('/winch/state', 'kite_interfaces/msg/WinchState', 'cdr', ''))
    for i in range(4000):
        msg = WinchState(cable_length_m=100.0 + i * 0.01, cable_speed_mps=0.5, valid=True)
        w.write('/winch/state', serialize_message(msg), int(1e9 + i * 1e7))
    w.close()
    return str(next(folder.glob('*.mcap')))


FAST_CASES = {('replay', 'truncated to half'), ('report', 'foreign (PNG header)'), ('report', 'truncated to half'),
              ('identify', 'corrupt chunk (32 bytes flipped)')}     # the rest: make soak (each is a process)


def _case(tool, label):
    marks = [] if (tool, label) in FAST_CASES else [pytest.mark.soak]
    return pytest.param(tool, label, marks=marks, id=f'{tool}-{label}')


@pytest.mark.parametrize('tool,label', [_case(t, lab) for t in ('replay', 'report', 'identify') for lab in LABELS])
def test_bad_bags_are_refused_by_replay_report_identify(tmp_path, tool, label):
    path = _bad_file(tmp_path, label)
    args = {'replay': [path, '--rate', '50'], 'report': [path, '--out', str(tmp_path / 'rep')],
            'identify': [path]}[tool]
    p = subprocess.run([kite_cli(), tool, *args], capture_output=True, text=True, timeout=120)
    out = p.stdout + p.stderr
    record(f'kite {tool}: {label} bag', reaction=f'exit {p.returncode}: ' + ' | '.join(out.strip().splitlines()[-2:]))
    assert 'Traceback' not in out, out
    assert os.path.basename(path) in out, out
    if label in DAMAGED:
        # what came before the damage is used, and the operator is told the file is cut short or damaged
        assert p.returncode != 0 or 'ends early' in out or 'damaged' in out, out
    else:
        assert p.returncode != 0, out
