"""A replayed bag on the console: the page shows the data and disables the commands.

A node named like `kite replay`'s (kite_replay) publishing /winch/state makes the console detect a
replay; with no live driver the E-STOP is disabled too (there is nothing to stop). The console with
replay:=true does the same without detection.
"""
import os
import sys
import threading

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from kite_interfaces.msg import WinchState

from helpers.procs import start_node, wait_for

playwright_api = pytest.importorskip('playwright.sync_api')
sys.path.insert(0, os.path.dirname(__file__))
import browser  # noqa: E402

pytestmark = pytest.mark.integration


class FakeReplay:
    """Stands in for `kite replay` (a node named kite_replay republishing recorded messages)."""

    def __init__(self):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=[])
        self.node = Node('kite_replay', context=self.ctx)
        self.pub = self.node.create_publisher(WinchState, '/winch/state', 10)
        self.k = 0
        self.node.create_timer(0.05, self.tick)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self.spin, daemon=True)
        self.thread.start()

    def tick(self):
        self.k += 1
        self.pub.publish(WinchState(estimator='lag', cable_length_m=150.0 + 0.1 * self.k,
                                    battery_voltage_v=24.5, valid=True))

    def spin(self):
        while self.running:
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join(2)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.mark.parametrize('how', ['detected', 'parameter'])
def test_replay_shows_data_with_commands_disabled(how):
    port = browser.free_port()
    args = ['-p', f'port:={port}']
    if how == 'parameter':
        args += ['-p', 'replay:=true', '-p', 'detect_replay:=false']
    console = start_node('kite_control', 'console', *args)
    replay = FakeReplay()
    try:
        assert wait_for(lambda: browser.served(f'http://127.0.0.1:{port}/'), 30), console.output()
        with playwright_api.sync_playwright() as p:
            b = browser.launch(p)
            page = browser.new_page(b)
            page.goto(f'http://127.0.0.1:{port}/')
            page.wait_for_function("document.getElementById('v-cable_length_m').textContent !== '—'", timeout=30000)
            page.wait_for_function('kiteConsole.lastFrame && kiteConsole.lastFrame.replay === true', timeout=20000)
            assert 'REPLAY' in page.locator('#banner').inner_text()
            assert page.locator('.mode[data-mode="4"]').is_disabled()
            assert page.locator('#estop').is_disabled()        # no live driver: nothing to stop
            shown = float(page.locator('#v-cable_length_m').inner_text())
            assert 150.0 < shown < 150.0 + 0.1 * replay.k + 1
            # a command that reaches the node anyway is refused there
            res = page.evaluate("""() => new Promise((ok) => {
                const ws = new WebSocket('ws://' + location.host + '/ws');
                ws.onmessage = (e) => { const m = JSON.parse(e.data);
                  if (m.type === 'hello') ws.send(JSON.stringify({cmd: 'set_mode', mode: 4, id: 7}));
                  if (m.type === 'result') { ws.close(); ok(m); } };
              })""")
            assert res['accepted'] is False and 'replay' in res['message']
            if how == 'detected':
                browser.screenshot(page, 'replay')
            b.close()
    finally:
        replay.close()
        console.stop()
