"""The console's web server with a stand-in backend (no ROS): files, WebSocket, token, commands."""
import concurrent.futures
import contextlib
import json
import urllib.error
import urllib.request

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from kite_control.console.commands import Outcome
from kite_control.console.server import ConsoleServer


class FakeBackend:
    def __init__(self):
        self.submitted, self.refusals, self.n = [], [], 0

    def hello(self):
        return {'type': 'hello', 'params': [], 'replay': False}

    def frame(self):
        self.n += 1
        return {'type': 'frame', 'n': self.n, 'bad': float('nan')}

    def submit(self, cmd, origin):
        self.submitted.append((cmd, origin))
        f = concurrent.futures.Future()
        f.set_result(Outcome(cmd.cmd == 'estop', f'did {cmd.cmd}'))
        return f

    def refused(self, cmd, origin, reason):
        self.refusals.append((cmd, reason))

    def precheck(self, cmd):
        return None

    def controller_mode(self):
        return 3     # RETRIEVE: leaving it needs no confirmation, leaving STOP would


@pytest.fixture
def server(request):
    host, token = getattr(request, 'param', ('127.0.0.1', ''))
    backend = FakeBackend()
    s = ConsoleServer(backend, host, 0, token=token, rate_hz=20, log=lambda _m: None, command_rate_hz=2)
    assert s.start(), s.error
    yield s, backend
    s.stop()


def _get(url, headers=None):
    req = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, r.read(), dict(r.headers)
    except urllib.error.HTTPError as e:
        return e.code, e.read(), dict(e.headers)


class _NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *args, **kwargs):
        return None


def _get_once(url, headers=None):
    """One request, redirects not followed."""
    try:
        with urllib.request.build_opener(_NoRedirect).open(urllib.request.Request(url, headers=headers or {}),
                                                          timeout=5) as r:
            return r.status, r.read(), dict(r.headers)
    except urllib.error.HTTPError as e:
        return e.code, e.read(), dict(e.headers)


def test_serves_page_assets_and_404(server):
    s, _ = server
    base = f'http://127.0.0.1:{s.port}'
    status, body, headers = _get(base + '/')
    assert status == 200 and b'E-STOP' in body and headers['Content-Type'].startswith('text/html')
    status, body, _ = _get(base + '/vendor/uplot/uPlot.iife.min.js')
    assert status == 200 and b'uPlot' in body
    assert _get(base + '/console.js')[0] == 200 and _get(base + '/console.css')[0] == 200
    assert _get(base + '/../../etc/passwd')[0] == 404
    assert _get(base + '/nope.html')[0] == 404


def test_websocket_hello_frames_and_commands(server):
    s, backend = server
    with connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5) as ws:
        assert json.loads(ws.recv(timeout=5))['type'] == 'hello'
        f1, f2 = json.loads(ws.recv(timeout=5)), json.loads(ws.recv(timeout=5))
        assert f1['type'] == 'frame' and f2['n'] > f1['n'] and f1['bad'] is None   # NaN sent as null
        ws.send(json.dumps({'cmd': 'estop', 'id': 1}))
        ws.send('garbage')
        results = []
        while len(results) < 2:
            m = json.loads(ws.recv(timeout=5))
            if m['type'] == 'result':
                results.append(m)
        by_id = {r['id']: r for r in results}
        assert by_id[1]['accepted'] and by_id[1]['message'] == 'did estop'
        assert not by_id[None]['accepted'] and 'not JSON' in by_id[None]['message']
        assert backend.submitted[0][1].startswith('console 127.0.0.1:')


def test_commands_are_rate_limited_but_estop_is_not(server):
    s, backend = server
    with connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5) as ws:
        for i in range(15):
            ws.send(json.dumps({'cmd': 'set_mode', 'mode': 0, 'id': i}))
        for i in range(15):
            ws.send(json.dumps({'cmd': 'estop', 'id': 100 + i}))
        results = {}
        while len(results) < 30:
            m = json.loads(ws.recv(timeout=5))
            if m['type'] == 'result':
                results[m['id']] = m
    limited = [i for i in range(15) if 'too many commands' in results[i]['message']]
    assert 3 <= len(limited) <= 5          # burst of 10, then refused
    assert all(results[100 + i]['accepted'] for i in range(15))
    assert len([r for r in backend.refusals if 'too many' in r[1]]) == len(limited)


@pytest.mark.parametrize('server', [('0.0.0.0', 's3cret')], indirect=True)
def test_network_bind_refuses_requests_without_the_token(server):
    s, _ = server
    base = f'http://127.0.0.1:{s.port}'
    assert _get(base + '/')[0] == 401
    assert _get(base + '/console.js')[0] == 401
    assert _get(base + '/?token=wrong')[0] == 403
    status, _, headers = _get_once(base + '/?token=s3cret&x=1')     # the token moves from the URL to a cookie
    assert status == 303 and headers['Location'] == '/?x=1' and 's3cret' not in headers['Location']
    assert 'kite_console_token=s3cret' in headers['Set-Cookie'] and 'HttpOnly' in headers['Set-Cookie']
    assert _get(base + '/console.js', {'Cookie': 'kite_console_token=s3cret'})[0] == 200
    with pytest.raises(InvalidStatus) as exc:
        connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5)
    assert exc.value.response.status_code == 401
    with pytest.raises(InvalidStatus) as exc:
        connect(f'ws://127.0.0.1:{s.port}/ws?token=bad', open_timeout=5)
    assert exc.value.response.status_code == 403
    with connect(f'ws://127.0.0.1:{s.port}/ws?token=s3cret', open_timeout=5) as ws:
        assert json.loads(ws.recv(timeout=5))['type'] == 'hello'
    assert s.refused_requests == 5


def test_cross_origin_websocket_refused(server):
    s, _ = server
    with pytest.raises(InvalidStatus) as exc:
        connect(f'ws://127.0.0.1:{s.port}/ws', origin='http://evil.example', open_timeout=5)
    assert exc.value.response.status_code == 403


def test_port_in_use_is_reported_not_raised(server):
    s, _ = server
    other = ConsoleServer(FakeBackend(), '127.0.0.1', s.port, log=lambda _m: None)
    assert not other.start()
    assert 'cannot listen' in other.error


def test_a_page_that_stops_acking_gets_no_queue_of_frames(server):
    s, _ = server
    with connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5) as ws:
        assert json.loads(ws.recv(timeout=5))['type'] == 'hello'
        first = json.loads(ws.recv(timeout=5))
        ws.send(json.dumps({'ack': first['seq']}))       # one ack, then silence: a starved page
        got = [first]
        deadline = s.period_s * 20                         # 20 ticks: unthrottled would send ~20 frames
        try:
            while True:
                got.append(json.loads(ws.recv(timeout=deadline)))
        except TimeoutError:
            pass
        assert len(got) <= 1 + 2, [g['seq'] for g in got]  # at most MAX_IN_FLIGHT beyond the acked one
        ws.send(json.dumps({'ack': got[-1]['seq']}))     # catching up resumes the stream
        nxt = json.loads(ws.recv(timeout=5))
        assert nxt['seq'] > got[-1]['seq']
    assert s.frames_skipped > 0


def test_new_data_goes_to_the_page_at_once_not_on_the_next_tick():
    s = ConsoleServer(FakeBackend(), '127.0.0.1', 0, rate_hz=20, log=lambda _m: None, keepalive_s=30.0)
    assert s.start(), s.error
    try:
        with connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5) as ws:
            assert json.loads(ws.recv(timeout=5))['type'] == 'hello'
            first = json.loads(ws.recv(timeout=5))         # a new page's first frame comes unasked
            ws.send(json.dumps({'ack': first['seq']}))
            with pytest.raises(TimeoutError):               # nothing new: no frame before the keep-alive
                ws.recv(timeout=1.0)
            s.notify()
            assert json.loads(ws.recv(timeout=5))['n'] > first['n']
    finally:
        s.stop()


def _result(ws, id_):
    while True:
        m = json.loads(ws.recv(timeout=5))
        if m['type'] == 'result' and m['id'] == id_:
            return m


def test_release_runs_only_with_the_nonce_of_the_same_page(server):
    s, backend = server
    with connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5) as ws, \
            connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5) as other:
        ws.send(json.dumps({'cmd': 'release_cable', 'id': 1}))
        first = _result(ws, 1)
        assert not first['accepted'] and 'confirmation required' in first['message']
        nonce = first['confirm']['nonce']
        other.send(json.dumps({'cmd': 'release_cable', 'id': 2, 'nonce': nonce}))   # another page: refused
        assert 'another page' in _result(other, 2)['message']
        assert not [c for c, _o in backend.submitted if c.cmd == 'release_cable']
        ws.send(json.dumps({'cmd': 'release_cable', 'id': 3, 'nonce': nonce}))
        assert _result(ws, 3)['message'] == 'did release_cable'
    assert [r for c, r in backend.refusals if c and c.cmd == 'release_cable' and 'confirmation required' in r]


def test_rate_limit_counts_the_client_not_the_socket(server):
    s, _ = server
    with contextlib.ExitStack() as stack:
        socks = [stack.enter_context(connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5)) for _ in range(3)]
        for i in range(15):
            socks[i % 3].send(json.dumps({'cmd': 'set_mode', 'mode': 0, 'id': i}))
        results = {}            # a refusal comes back at once, an executed command later: out of order
        for k, ws in enumerate(socks):
            want = set(range(k, 15, 3))
            while not want <= results.keys():
                m = json.loads(ws.recv(timeout=5))
                if m['type'] == 'result':
                    results[m['id']] = m
        limited = [i for i in range(15) if 'too many commands' in results[i]['message']]
    assert 3 <= len(limited) <= 5          # one burst of 10 for the client, not 10 per socket


def test_pages_are_capped_per_client(server):
    s, _ = server
    with contextlib.ExitStack() as stack:
        socks = [stack.enter_context(connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5))
                 for _ in range(s.cap.per_client)]
        for w in socks:
            assert json.loads(w.recv(timeout=5))['type'] == 'hello'
        with pytest.raises(InvalidStatus) as exc:
            connect(f'ws://127.0.0.1:{s.port}/ws', open_timeout=5)
        assert exc.value.response.status_code == 503


@pytest.mark.parametrize('server', [('0.0.0.0', 's3cret-s3cret-s3cret')], indirect=True)
def test_wrong_tokens_are_throttled_per_client(server):
    s, _ = server
    base = f'http://127.0.0.1:{s.port}'
    codes = [_get(base + f'/?token=guess{i}')[0] for i in range(s.fails.free + 1)]
    assert codes[:s.fails.free] == [403] * s.fails.free and codes[-1] == 403
    assert _get(base + '/?token=guess-more')[0] == 429          # locked out, whatever comes next
    assert _get_once(base + '/?token=s3cret-s3cret-s3cret')[0] == 429
    assert s.throttled_requests == 2
