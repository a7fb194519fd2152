"""Commands from the page: parsing, replay refusal, the OperatorCommand record, rate limiting."""
import json

import pytest

from kite_control.console.commands import Outcome, allowed_now, parse_command, record_fields, result_frame
from kite_control.console.ratelimit import TokenBucket, frame_period_s


def test_parse_known_commands():
    c, err = parse_command('{"cmd": "estop", "id": 3}')
    assert err is None and c.cmd == 'estop' and c.id == 3 and c.args == {}
    c, _ = parse_command('{"cmd": "set_mode", "mode": "auto"}')
    assert c.args == {'mode': 4}
    c, _ = parse_command('{"cmd": "set_mode", "mode": 2}')
    assert c.args == {'mode': 2}
    c, _ = parse_command('{"cmd": "set_param", "name": "deploy_current_a", "value": 12, "junk": 1}')
    assert c.args == {'name': 'deploy_current_a', 'value': 12}
    c, _ = parse_command('{"cmd": "record", "on": false}')
    assert c.args == {'on': False}


def test_parse_refuses_bad_input_with_reason():
    cases = ['not json', '[1,2]', '{"cmd": "format_disk"}', '{"cmd": "set_mode", "mode": 6}',
             '{"cmd": "set_mode", "mode": true}', '{"cmd": "set_mode"}', '{"cmd": "set_param", "name": 3}',
             '{"cmd": "record", "on": "yes"}', b'\x00\x01', '{"cmd": "estop", "pad": "' + 'x' * 5000 + '"}']
    for text in cases:
        c, err = parse_command(text)
        assert c is None and err, text


def test_replay_disables_commands_but_not_a_live_estop():
    estop, _ = parse_command('{"cmd": "estop"}')
    mode, _ = parse_command('{"cmd": "set_mode", "mode": 4}')
    assert allowed_now(mode, replay=False, estop_live=True) is None
    assert 'replay' in allowed_now(mode, replay=True, estop_live=True)
    assert allowed_now(estop, replay=True, estop_live=True) is None
    assert 'replay' in allowed_now(estop, replay=True, estop_live=False)


def test_record_fields_and_result_frame():
    c, _ = parse_command('{"cmd": "set_param", "name": "cable_max_m", "value": 150, "id": 9}')
    f = record_fields(c, 'console 127.0.0.1:5000', Outcome(False, 'out of range'))
    assert f['origin'] == 'console 127.0.0.1:5000' and f['command'] == 'set_param' and f['target'] == 'controller'
    assert json.loads(f['arguments']) == {'name': 'cable_max_m', 'value': 150}
    assert f['accepted'] is False and f['result'] == 'out of range'
    r = result_frame(c, Outcome(True, 'ok', {'value': 150.0}))
    assert r == {'type': 'result', 'id': 9, 'cmd': 'set_param', 'accepted': True, 'message': 'ok', 'value': 150.0}


def test_token_bucket_limits_rate_and_refills():
    b = TokenBucket(rate_hz=5, burst=3)
    assert [b.allow(0.0) for _ in range(4)] == [True, True, True, False]
    assert not b.allow(0.1)          # 0.5 token: not yet
    assert b.allow(0.25)             # 1.25 tokens
    assert sum(b.allow(10.0 + i * 0.01) for i in range(10)) == 3


def test_a_frame_stream_as_fast_as_the_frame_rate_does_not_wait_for_its_jitter():
    frames = TokenBucket(rate_hz=10, burst=1.5)      # the console's frame clock at 10 Hz
    assert frames.wait_s(0.0) == 0.0 and frames.allow(0.0)
    assert frames.wait_s(0.01) == pytest.approx(0.04)         # two frames at once: not within a period
    for k in range(1, 100):                                   # 10 Hz data, 3 ms early or late: never held back
        t = k * 0.1 + (0.003 if k % 2 else -0.003)
        assert frames.wait_s(t) == 0.0, k
        frames.allow(t)
    sent = 0
    for k in range(1000):                                     # a 125 Hz stream: no more than the rate
        t = 20.0 + k * 0.008
        if frames.wait_s(t) == 0.0:
            sent += frames.allow(t)
    assert 80 <= sent <= 82                                   # 8 s at 10 Hz (+ the burst)


def test_frame_period_is_clamped_to_10_to_20_hz():
    assert frame_period_s(20) == 0.05 and frame_period_s(100) == 0.05
    assert frame_period_s(1) == 0.1 and frame_period_s(15) == 1 / 15
