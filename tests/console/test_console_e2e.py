"""End to end: the console page in headless Chromium against the simulated graph.

Real processes: sim, winch_driver (or, while that executable is still the minimal node, the TEST
STAND-IN in standin_driver.py), estimator, controller, mavlink_bridge, and two consoles (loopback;
0.0.0.0 with a token). The page must load, show live values, change a set-point on the controller,
refuse an invalid one with the reason, and on E-STOP the simulator must see neutral pulses within
200 ms; a request without the token to the network-bound console is refused.
"""
import json
import math
import os
import socket
import sys
import time
import urllib.error
import urllib.request

import pytest
from rcl_interfaces.srv import GetParameters

from kite_common.timeutil import stamp_to_s as stamp_s
from kite_interfaces.msg import HwServo, OperatorCommand, SimTruth, WinchState

from helpers.procs import Proc, start_node, wait_for
from helpers.ros import Watcher

playwright_api = pytest.importorskip('playwright.sync_api')
sys.path.insert(0, os.path.dirname(__file__))
import browser  # noqa: E402

pytestmark = pytest.mark.integration
NEUTRAL = 1500.0
TOKEN = 'e2e-token-7f3a-0c91d2'      # at least 16 characters (console/auth.py MIN_TOKEN_CHARS)


def free_port(kind=socket.SOCK_STREAM) -> int:
    return free_ports(1, kind)[0]


def free_ports(n: int, kind=socket.SOCK_STREAM) -> list:
    """n different free ports: all held open at once (two closed-and-reopened probes can get the same one,
    and the second console then fails to bind while the first answers in its place)."""
    socks = [socket.socket(socket.AF_INET, kind) for _ in range(n)]
    try:
        for s in socks:
            s.bind(('0.0.0.0', 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def neutral(main_us, storage_us, engaged=True) -> bool:
    return (not engaged) or (abs(main_us - NEUTRAL) < 1.0 and abs(storage_us - NEUTRAL) < 1.0)


class Graph:
    def __init__(self):
        self.procs = []
        self.watcher = Watcher('console_e2e_watcher')
        self.servo = []     # (wall time of arrival, main, storage, engaged)
        self.truth = []
        self.servo_at = []  # (the driver's stamp: when it wrote the frame, main, storage, engaged)
        self.truth_at = []  # (the sim's stamp: when it had these pulses, main, storage, engaged)
        n = self.watcher.node
        n.create_subscription(HwServo, '/hw/servo', self._on_servo, 50)
        self.events = []    # (wall time, SimTruth.events)
        n.create_subscription(SimTruth, '/sim/truth', self._on_truth, 50)
        self.watcher.subscribe(OperatorCommand, '/console/commands')
        self.watcher.subscribe(WinchState, '/winch/state', keep=50)
        self.driver_kind = 'real'

    def _on_servo(self, m):
        self.servo.append((time.time(), m.main_pulse_us, m.storage_pulse_us, m.engaged))
        self.servo_at.append((stamp_s(m.header.stamp), m.main_pulse_us, m.storage_pulse_us, m.engaged))

    def _on_truth(self, m):
        self.truth.append((time.time(), m.main_pulse_us, m.storage_pulse_us, m.pulses_engaged))
        self.truth_at.append((stamp_s(m.header.stamp), m.main_pulse_us, m.storage_pulse_us, m.pulses_engaged))
        self.events.append((time.time(), m.events))

    def released(self, since: float = 0.0) -> bool:
        return any(e & SimTruth.EVENT_RELEASED for t, e in self.events if t >= since)

    def start(self, *args, **kw):
        p = start_node(*args, **kw)
        self.procs.append(p)
        return p

    def has_service(self, name):
        return name in [s for s, _ in self.watcher.node.get_service_names_and_types()]

    def param(self, node, name):
        r = self.watcher.call(GetParameters, f'/{node}/get_parameters', GetParameters.Request(names=[name]), 10)
        return r.values[0].double_value

    def use_standin_driver(self, why: str) -> None:
        print(f'console e2e: TEST STAND-IN driver replaces the real one: {why}')
        self.driver.stop()
        self.procs.remove(self.driver)
        here = os.path.dirname(os.path.abspath(__file__))
        self.driver = Proc([sys.executable, os.path.join(here, 'standin_driver.py')], name='standin_driver')
        self.procs.append(self.driver)
        self.driver_kind = f'TEST STAND-IN ({why})'
        assert self.watcher.wait_for(lambda: 'winch_driver' in [
            n for n, _ in self.watcher.node.get_node_names_and_namespaces()], 15), self.driver.output()
        assert self.watcher.wait_for(lambda: self.has_service('/winch_driver/estop'), 15), self.driver.output()

    def driving(self) -> bool:
        return bool(self.servo) and not neutral(*self.servo[-1][1:]) and time.time() - self.servo[-1][0] < 0.5

    def stop(self):
        for p in reversed(self.procs):
            p.stop(8)
        self.watcher.close()


@pytest.fixture(scope='module')
def graph():
    g = Graph()
    mav = free_port(socket.SOCK_DGRAM)
    g.port, g.net_port = free_ports(2)
    try:
        g.start('kite_sim', 'sim', '-p', f'mavlink_url:=udpout:127.0.0.1:{mav}')
        # Trip limits at the ends of their ranges keep the drive running until the E-STOP stops it (the
        # test is about the page's E-STOP, not the driver's own trips: tests/driver has those).
        g.driver = g.start('kite_winch_driver', 'winch_driver', '-p', 'main_peak_current_a:=50.0',
                           '-p', 'main_peak_readings:=25',
                           '-p', 'current_ratio_min:=0.0', '-p', 'current_ratio_max:=1.0',
                           '-p', 'encoder_stale_s:=5.0', '-p', 'watchdog_timeout_s:=0.5')
        g.start('kite_control', 'estimator')
        # a loaded test machine delivers /winch/state late: a longer staleness timeout than the field's
        g.start('kite_control', 'controller', '-p', 'reactions.estimate_timeout_s:=2.0')
        g.start('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{mav}')
        g.console = g.start('kite_control', 'console', '-p', f'port:={g.port}')
        g.net_console = g.start('kite_control', 'console', '-r', '__node:=console_net', '-p', 'bind_address:=0.0.0.0',
                                '-p', f'port:={g.net_port}', '-p', f'token:={TOKEN}')
        # The real driver when it is complete enough to offer /winch_driver/estop, otherwise the
        # stand-in. KITE_CONSOLE_E2E_DRIVER=real or =standin forces one.
        choice = os.environ.get('KITE_CONSOLE_E2E_DRIVER', 'auto')
        if choice == 'standin':
            g.use_standin_driver('KITE_CONSOLE_E2E_DRIVER=standin')
        elif not g.watcher.wait_for(lambda: g.has_service('/winch_driver/estop'), 15):
            assert choice != 'real', 'the real winch_driver offers no /winch_driver/estop'
            g.use_standin_driver('the winch_driver executable offers no /winch_driver/estop')
        assert g.watcher.wait_for(lambda: g.has_service('/controller/set_mode'), 15), 'controller has no set_mode'
        yield g
    finally:
        g.stop()


@pytest.fixture(scope='module')
def chromium():
    with playwright_api.sync_playwright() as p:
        b = browser.launch(p)
        yield b
        b.close()


@pytest.fixture(scope='module')
def page(graph, chromium):
    pg = browser.new_page(chromium)
    errors = []
    pg.on('pageerror', lambda e: errors.append(str(e)))
    assert wait_for(lambda: _status(f'http://127.0.0.1:{graph.port}/') == 200, 30), graph.console.output()
    pg.goto(f'http://127.0.0.1:{graph.port}/')
    pg.errors = errors
    yield pg


def _status(url, headers=None):
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {}), timeout=5) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code
    except OSError:
        return None


def text(page, sel):
    return page.locator(sel).inner_text()


def test_page_loads_and_live_values_change(graph, page):
    page.wait_for_function('window.kiteConsole && kiteConsole.connected && kiteConsole.frames > 5', timeout=60000)
    page.wait_for_function("document.getElementById('v-cable_length_m').textContent !== '—'", timeout=60000)
    first = page.evaluate('kiteConsole.lastFrame.winch_seq')
    page.wait_for_function(f'kiteConsole.lastFrame.winch_seq > {first} + 3', timeout=30000)
    # the shown length follows /winch/state
    shown = float(text(page, '#v-cable_length_m'))
    latest = graph.watcher.last('/winch/state').cable_length_m
    assert abs(shown - latest) < 2.0, (shown, latest)
    # the plots hold the samples (uPlot canvases drawn), the health panel lists the nodes
    assert page.locator('#c-length canvas').count() >= 1
    # the health panel: nodes in the graph are not greyed out, the recorder (not started) is
    page.wait_for_function("document.querySelector('#health tr[data-key=estimator]').className === 'up' && "
                           "document.querySelector('#health tr[data-key=controller]').className === 'up'",
                           timeout=30000)
    assert page.locator('#health tr[data-key=recorder]').get_attribute('class') == 'down'
    page.wait_for_function("document.querySelectorAll('#setpoints input').length >= 5", timeout=15000)
    page.wait_for_function("kiteConsole.lastFrame.controller !== null", timeout=30000)
    mode = page.evaluate('kiteConsole.lastFrame.controller.mode_name')
    page.wait_for_function(f"document.getElementById('mode-name').textContent === '{mode}'", timeout=30000)
    assert page.errors == []
    browser.screenshot(page, 'live')


def test_setpoint_change_reaches_the_controller(graph, page):
    before = graph.param('controller', 'cycle.deploy_current_a')
    target = 17.5 if abs(before - 17.5) > 0.1 else 18.5
    box = page.locator('#setpoints input[name="cycle.deploy_current_a"]')
    box.fill(str(target))
    page.locator('#setpoints tr[data-name="cycle.deploy_current_a"] .set').click()
    page.wait_for_function("document.querySelector('#setpoints tr.msg[data-for=\"cycle.deploy_current_a\"]')"
                           ".textContent"
                           ".startsWith('set:')", timeout=30000)
    assert graph.watcher.wait_for(lambda: abs(graph.param('controller', 'cycle.deploy_current_a') - target) < 1e-9, 10)
    rec = graph.watcher.wait_for_message('/console/commands', 5, lambda m: m.command == 'set_param' and m.accepted)
    assert rec is not None and json.loads(rec.arguments) == {'name': 'cycle.deploy_current_a', 'value': target}
    assert rec.origin.startswith('console 127.0.0.1:')


def test_invalid_setpoint_refused_in_page_with_reason(graph, page):
    before = graph.param('controller', 'cycle.deploy_current_a')
    n_cmds = graph.watcher.count('/console/commands')
    page.locator('#setpoints input[name="cycle.deploy_current_a"]').fill('99')
    page.locator('#setpoints tr[data-name="cycle.deploy_current_a"] .set').click()
    msg = page.locator('#setpoints tr.msg[data-for="cycle.deploy_current_a"]')
    assert 'out of range' in msg.inner_text() and '[0, 40] A' in msg.inner_text()
    assert 'invalid' in page.locator('#setpoints input[name="cycle.deploy_current_a"]').get_attribute('class')
    browser.screenshot(page, 'setpoint-refused')
    # ... and again by the console node when a page skips its own check
    res = page.evaluate("""() => new Promise((ok) => {
        const ws = new WebSocket('ws://' + location.host + '/ws');
        ws.onmessage = (e) => { const m = JSON.parse(e.data);
          const bad = {cmd: 'set_param', name: 'cycle.deploy_current_a', value: 99, id: 1};
          if (m.type === 'hello') ws.send(JSON.stringify(bad));
          if (m.type === 'result') { ws.close(); ok(m); } };
      })""")
    assert res['accepted'] is False and 'out of range' in res['message']
    # ... and by the controller for what only it knows (cable_min_m must stay below cable_max_m)
    cmax = graph.param('controller', 'cycle.cable_max_m')
    page.locator('#setpoints input[name="cycle.cable_min_m"]').fill(f'{cmax + 10:g}')
    page.locator('#setpoints tr[data-name="cycle.cable_min_m"] .set').click()
    page.wait_for_function("document.querySelector('#setpoints tr.msg[data-for=\"cycle.cable_min_m\"]').textContent"
                           ".startsWith('refused by the node')", timeout=30000)
    assert graph.param('controller', 'cycle.deploy_current_a') == before
    assert graph.param('controller', 'cycle.cable_min_m') < cmax
    assert graph.watcher.wait_for(lambda: graph.watcher.count('/console/commands') >= n_cmds + 2, 5)


def test_estop_makes_the_simulator_see_neutral_pulses_and_they_stay(graph, page):
    # Something must be driving first, or the test could not fail: the operator presses LAUNCH
    # (glider on the ground: main drive ramps towards -24 V, storage -12 V) and the driver follows.
    # The controller refuses LAUNCH until the estimate is valid (its reason shows on the page): press
    # again, as the operator would, until the deadline.
    page.wait_for_function("document.getElementById('mode-name').textContent === 'STOP'", timeout=30000)
    deadline = time.monotonic() + 45
    while time.monotonic() < deadline and not graph.driving():
        page.locator('.mode[data-mode="1"]').click()
        page.wait_for_function("!document.querySelector('.mode.pending')", timeout=30000)
        graph.watcher.wait_for(graph.driving, 3)
    assert graph.driving(), (
        f'the graph never drove the winch ({graph.driver_kind} driver): ' + text(page, '#reason') + ' / '
        + text(page, '#alarms') + '\n' + graph.watcher.endpoints('/hw/encoder', '/hw/analog', '/winch/sensors')
        + '\n--- driver:\n' + graph.driver.output()[-2000:])
    page.keyboard.press('Space')
    page.wait_for_function('kiteConsole.estopWall !== undefined', timeout=30000)
    pressed = page.evaluate('kiteConsole.estopWall') / 1000.0
    before = [s for s in graph.servo if s[0] < pressed]
    assert before and not neutral(*before[-1][1:]), 'the drive went neutral on its own before the press'

    def first_neutral(samples):
        after = [s for s in samples if s[0] >= pressed]
        return next((s[0] for s in after if neutral(*s[1:])), None)
    assert graph.watcher.wait_for(lambda: first_neutral(graph.servo_at) and first_neutral(graph.truth_at), 5)
    # the bound is on the stamps of the driver (neutral frame written) and of the sim (neutral pulses received),
    # on the same system clock as the page's press: when the winch saw it, not when this test's thread got round
    # to the message (arrival times, printed beside, carry the test process's own delay)
    servo_ms = (first_neutral(graph.servo_at) - pressed) * 1000
    truth_ms = (first_neutral(graph.truth_at) - pressed) * 1000
    arrivals = [(first_neutral(x) or math.nan) - pressed for x in (graph.servo, graph.truth)]
    said = (f'e-stop -> neutral frame written {servo_ms:.0f} ms, pulses at the sim {truth_ms:.0f} ms; arrived here '
            f'{arrivals[0] * 1000:.0f} / {arrivals[1] * 1000:.0f} ms ({graph.driver_kind} driver)')
    print(said)
    assert servo_ms <= 200 and truth_ms <= 200, said
    # stays neutral
    time.sleep(0.5)   # let more frames arrive; the check below is on their content, not on timing
    settled = first_neutral(graph.servo)
    assert all(neutral(*s[1:]) for s in graph.servo if s[0] >= settled)
    rec = graph.watcher.wait_for_message('/console/commands', 5, lambda m: m.command == 'estop')
    assert rec is not None and rec.target == 'winch_driver+controller'
    page.wait_for_function("document.getElementById('reason').textContent.startsWith('E-STOP:')", timeout=30000)
    page.wait_for_function("document.querySelector('.mode.current') && "
                           "document.querySelector('.mode.current').dataset.mode === '0'", timeout=30000)
    browser.screenshot(page, 'estop')


def test_network_console_refuses_requests_without_the_token(graph, chromium):
    base = f'http://127.0.0.1:{graph.net_port}'
    assert wait_for(lambda: _status(base + '/', {'Authorization': 'Bearer ' + TOKEN}) == 200, 20), \
        graph.net_console.output()
    assert _status(base + '/') == 401
    assert _status(base + '/console.js') == 401
    assert _status(base + '/?token=wrong') == 403
    pg = browser.new_page(chromium)
    resp = pg.goto(base + '/')
    assert resp.status == 401
    pg.goto(base + '/?token=' + TOKEN)          # with the token: page, assets (cookie) and WebSocket
    pg.wait_for_function('window.kiteConsole && kiteConsole.connected && kiteConsole.frames > 2', timeout=30000)


def _ws_command(port, cmd, n=1):
    """A bare WebSocket client (no page): send cmd, return the console's result."""
    from websockets.sync.client import connect
    with connect(f'ws://127.0.0.1:{port}/ws', open_timeout=10) as ws:
        ws.send(json.dumps({**cmd, 'id': n}))
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            m = json.loads(ws.recv(timeout=20))
            if m['type'] == 'result' and m['id'] == n:
                return m
    raise AssertionError(f'no result for {cmd}')


def test_release_without_the_servers_confirmation_leaves_the_tether_attached(graph, page):
    """Last in this module: its second half releases the cable."""
    assert graph.watcher.wait_for(lambda: graph.events, 10) and not graph.released()
    res = _ws_command(graph.port, {'cmd': 'release_cable'})
    assert not res['accepted'] and 'confirmation required' in res['message'], res
    forged = _ws_command(graph.port, {'cmd': 'release_cable', 'nonce': res['confirm']['nonce']}, 2)   # another session
    assert not forged['accepted'] and 'confirmation' in forged['message'], forged
    rec = graph.watcher.wait_for_message('/console/commands', 5, lambda m: m.command == 'release_cable')
    assert rec is not None and not rec.accepted and 'confirmation' in rec.result
    # the tether stays attached for as long as a confirmation could have come back, and longer
    t_check = time.time() + res['confirm']['ttl_s'] + 1.0
    assert graph.watcher.wait_for(lambda: graph.events and graph.events[-1][0] > t_check, 30)
    assert not graph.released(), 'the sim released the cable on an unconfirmed request'
    # the page's two presses carry the nonce: the same request now does release (the refusal above was the
    # rule). A loaded machine may let the armed button expire before the second click lands: press again.
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not page.evaluate(
            "kiteConsole.results.some((m) => m.cmd === 'release_cable' && m.accepted)"):
        page.locator('#release').click()
        page.wait_for_function("document.getElementById('release').classList.contains('confirm')", timeout=30000)
        assert 'Press again' in text(page, '#release')
        page.locator('#release').click()
        page.wait_for_function("!document.getElementById('release').classList.contains('pending')", timeout=30000)
    results = page.evaluate("kiteConsole.results.filter((m) => m.cmd === 'release_cable')")
    assert any(m['accepted'] for m in results), results
    assert graph.watcher.wait_for(graph.released, 20), text(page, '#reason')
