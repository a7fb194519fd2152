"""Who may open the console: loopback without a token, elsewhere only with it (401/403)."""
from kite_control.console.auth import COOKIE, check_request, is_loopback, presented_token, serve_refusal


def test_loopback_detection():
    assert is_loopback('127.0.0.1') and is_loopback('::1') and is_loopback('localhost')
    assert not is_loopback('0.0.0.0') and not is_loopback('192.168.1.5') and not is_loopback('laptop')


def test_non_loopback_bind_needs_a_token_to_serve():
    assert serve_refusal('127.0.0.1', '') is None
    assert 'token' in serve_refusal('0.0.0.0', '')
    assert serve_refusal('0.0.0.0', 's3cret-s3cret-s3cret') is None
    assert 'at least 16' in serve_refusal('0.0.0.0', 's3cret')   # a typed word is no secret


def test_token_from_query_header_or_cookie():
    assert presented_token('/?token=abc', {}) == 'abc'
    assert presented_token('/ws', {'Authorization': 'Bearer xyz'}) == 'xyz'
    assert presented_token('/console.js', {'Cookie': f'a=1; {COOKIE}=k1'}) == 'k1'
    assert presented_token('/', {'Cookie': 'garbage;;=='}) is None
    assert presented_token('/', {}) is None


def test_token_required_on_network_bind():
    h = {'Host': '10.0.0.2:8080'}
    assert check_request('/', h, 'tok', '0.0.0.0', False)[0] == 401
    assert check_request('/?token=nope', h, 'tok', '0.0.0.0', False)[0] == 403
    assert check_request('/?token=tok', h, 'tok', '0.0.0.0', False) is None
    assert check_request('/ws', dict(h, Cookie=f'{COOKIE}=tok'), 'tok', '0.0.0.0', True) is None
    assert check_request('/ws', h, 'tok', '0.0.0.0', True)[0] == 401


def test_loopback_without_token_checks_host_and_origin():
    ok = {'Host': '127.0.0.1:8080', 'Origin': 'http://127.0.0.1:8080'}
    assert check_request('/ws', ok, '', '127.0.0.1', True) is None
    assert check_request('/', {'Host': 'localhost:8080'}, '', '127.0.0.1', False) is None
    # DNS rebinding: a foreign name resolving to 127.0.0.1
    assert check_request('/', {'Host': 'evil.example:8080'}, '', '127.0.0.1', False)[0] == 403
    # a page of another site opening our WebSocket
    bad = {'Host': '127.0.0.1:8080', 'Origin': 'http://evil.example'}
    assert check_request('/ws', bad, '', '127.0.0.1', True)[0] == 403
    assert check_request('/ws', {'Host': '127.0.0.1:8080'}, '', '127.0.0.1', True) is None  # no Origin: not a browser
