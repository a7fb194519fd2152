"""The server's confirmation of dangerous commands, the per-client limits and the token throttle (no ROS)."""
import itertools

import pytest

from kite_control.console.auth import MIN_TOKEN_CHARS, FailedAttempts, new_token, serve_refusal
from kite_control.console.commands import parse_command
from kite_control.console.confirm import NonceBook, gate, prompt_for
from kite_control.console.ratelimit import ClientBuckets, ConnectionCap
from kite_model.contract import MODE_AUTO, MODE_DEPLOY, MODE_FAULT, MODE_STOP


def cmd(text):
    c, why = parse_command(text)
    assert c is not None, why
    return c


def book(ttl_s=5.0):
    n = itertools.count()
    return NonceBook(ttl_s, make_nonce=lambda: f'n{next(n)}')


def test_which_commands_need_a_confirmation():
    assert prompt_for(cmd('{"cmd": "release_cable"}'), MODE_AUTO)
    assert prompt_for(cmd('{"cmd": "rearm"}'), MODE_STOP)
    assert prompt_for(cmd('{"cmd": "set_mode", "mode": "LAUNCH"}'), MODE_STOP)
    assert prompt_for(cmd('{"cmd": "set_mode", "mode": "AUTO"}'), MODE_STOP)       # leaving STOP
    assert prompt_for(cmd('{"cmd": "set_mode", "mode": "DEPLOY"}'), MODE_FAULT)    # leaving FAULT
    assert prompt_for(cmd('{"cmd": "set_mode", "mode": "AUTO"}'), None)            # mode unknown: as stopped
    assert prompt_for(cmd('{"cmd": "set_mode", "mode": "AUTO"}'), MODE_DEPLOY) is None
    assert prompt_for(cmd('{"cmd": "set_mode", "mode": "STOP"}'), None) is None    # stopping never waits
    assert prompt_for(cmd('{"cmd": "estop"}'), None) is None
    assert prompt_for(cmd('{"cmd": "record", "on": true}'), MODE_STOP) is None


def test_a_release_without_the_nonce_is_refused_and_given_one():
    b, release = book(), cmd('{"cmd": "release_cable"}')
    out = gate(b, 'page1', release, MODE_AUTO, 0.0)
    assert not out.accepted and 'confirmation required' in out.message
    assert out.extra['confirm']['nonce'] == 'n0' and 'cannot be undone' in out.extra['confirm']['prompt']
    again = cmd('{"cmd": "release_cable", "nonce": "n0"}')
    assert gate(b, 'page1', again, MODE_AUTO, 2.0) is None            # the same page, in time: runs
    assert 'unknown or used' in gate(b, 'page1', again, MODE_AUTO, 2.5).message   # once only


def test_a_nonce_is_bound_to_its_page_its_command_and_its_time():
    b = book(ttl_s=5.0)
    gate(b, 'page1', cmd('{"cmd": "set_mode", "mode": "AUTO"}'), MODE_STOP, 0.0)          # n0
    other_page = gate(b, 'page2', cmd('{"cmd": "set_mode", "mode": "AUTO", "nonce": "n0"}'), MODE_STOP, 1.0)
    assert 'another page' in other_page.message
    other_cmd = gate(b, 'page1', cmd('{"cmd": "set_mode", "mode": "LAUNCH", "nonce": "n0"}'), MODE_STOP, 1.0)
    assert 'another command' in other_cmd.message
    gate(b, 'page1', cmd('{"cmd": "rearm"}'), MODE_STOP, 10.0)                               # n1
    late = gate(b, 'page1', cmd('{"cmd": "rearm", "nonce": "n1"}'), MODE_STOP, 15.0)
    assert not late.accepted and ('expired' in late.message or 'unknown' in late.message)
    assert 'unknown' in gate(b, 'page1', cmd('{"cmd": "rearm", "nonce": "forged"}'), MODE_STOP, 16.0).message


def test_closing_a_page_forgets_its_nonces_and_a_page_cannot_hoard_them():
    b = book()
    for i in range(50):
        gate(b, 'page1', cmd('{"cmd": "release_cable"}'), MODE_AUTO, 0.01 * i)
    assert len(b) <= 8
    b.forget('page1')
    assert len(b) == 0


def test_nonce_book_refuses_a_ttl_out_of_range():
    with pytest.raises(ValueError, match=r'ttl_s = 0.1 is outside 0.5 .. 60 s'):
        NonceBook(0.1)


def test_rate_limit_is_per_client_address_not_per_socket():
    buckets = ClientBuckets(rate_hz=1.0, burst=3)
    assert [buckets.allow('10.0.0.2', 0.0) for _ in range(4)] == [True, True, True, False]
    assert buckets.allow('10.0.0.3', 0.0)            # another client has its own
    assert buckets.allow('10.0.0.2', 1.0)            # refilled at the rate
    few = ClientBuckets(rate_hz=1.0, burst=3, max_clients=2)
    few.allow('a', 0.0), few.allow('b', 0.0)
    assert few.allow('c', 100.0) and len(few._buckets) <= 2   # refilled ones are forgotten, nothing grows


def test_connections_are_capped_in_total_and_per_client():
    cap = ConnectionCap(total=3, per_client=2)
    cap.opened('a'), cap.opened('a')
    assert 'from a: at most 2' in cap.refusal('a')
    cap.opened('b')
    assert 'at most 3' in cap.refusal('c')
    cap.closed('a')
    assert cap.refusal('c') is None


def test_wrong_tokens_are_throttled_with_a_growing_back_off():
    f = FailedAttempts(free=3, first_s=1.0, max_s=4.0)
    for _ in range(3):
        f.failed('x', 0.0)
        assert f.locked('x', 0.0) is None
    f.failed('x', 0.0)
    assert f.locked('x', 0.5) == pytest.approx(0.5) and f.locked('x', 1.0) is None
    f.failed('x', 1.0), f.failed('x', 1.0), f.failed('x', 1.0)
    assert f.locked('x', 1.0) == pytest.approx(4.0)   # doubled up to max_s
    assert f.locked('y', 1.0) is None                  # per client
    f.succeeded('x')
    assert f.locked('x', 1.0) is None


def test_tokens_short_ones_refused_and_generated_ones_long_enough():
    assert 'token' in serve_refusal('0.0.0.0', 'short') and "5 characters long" in serve_refusal('0.0.0.0', 'short')
    assert serve_refusal('0.0.0.0', 'x' * MIN_TOKEN_CHARS) is None
    t1, t2 = new_token(), new_token()
    assert t1 != t2 and len(t1) >= MIN_TOKEN_CHARS and serve_refusal('0.0.0.0', t1) is None
