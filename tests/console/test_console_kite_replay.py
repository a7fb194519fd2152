"""`kite replay --rate 10` drives the console: the real replay tool (node kite_replay) plays a bag of
/winch/state at ten times its speed; the page detects the replay, disables the commands and shows
the recorded values as they come."""
import os
import re
import subprocess
import sys

import pytest
from rclpy.serialization import serialize_message

from kite_common.timeutil import s_to_stamp
from kite_control.bag.mcap_writer import BagWriter, qos_profile_dict, qos_yaml
from kite_control.bag.storage import TopicInfo
from kite_interfaces.msg import WinchState

from helpers.procs import start_node, wait_for

playwright_api = pytest.importorskip('playwright.sync_api')
sys.path.insert(0, os.path.dirname(__file__))
import browser  # noqa: E402

pytestmark = pytest.mark.integration


def _bag(folder, seconds=60.0, rate_hz=125.0):
    """/winch/state paying out from 100 m at 1 m/s (at R = 10, 10 m of cable a wall second)."""
    w = BagWriter(folder)
    w.create_topic(TopicInfo('/winch/state', 'kite_interfaces/msg/WinchState', 'cdr',
                             qos_yaml([qos_profile_dict(depth=500)])))
    t0 = 1_800_000_000.0
    for k in range(int(seconds * rate_hz)):
        t = k / rate_hz
        msg = WinchState(estimator='kalman', cable_length_m=100.0 + t, cable_speed_mps=1.0,
                         battery_voltage_v=24.0, valid=True)
        msg.header.stamp = s_to_stamp(t0 + t)
        w.write('/winch/state', serialize_message(msg), int((t0 + t) * 1e9))
    w.close()


def test_kite_replay_at_rate_10_drives_the_console(tmp_path):
    _bag(str(tmp_path / 'b'))
    port = browser.free_port()
    console = start_node('kite_control', 'console', '-p', f'port:={port}')
    kite = os.path.join(os.path.dirname(sys.executable), 'kite')
    replay = None
    try:
        assert wait_for(lambda: browser.served(f'http://127.0.0.1:{port}/'), 30), console.output()
        replay = subprocess.Popen([kite if os.path.exists(kite) else 'kite', 'replay', str(tmp_path / 'b'),
                                   '--rate', '10', '--wait-for-subscribers', '30'],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        with playwright_api.sync_playwright() as p:
            b = browser.launch(p)
            page = browser.new_page(b)
            page.goto(f'http://127.0.0.1:{port}/')
            page.wait_for_function('kiteConsole.lastFrame && kiteConsole.lastFrame.replay === true', timeout=30000)
            assert 'REPLAY' in page.locator('#banner').inner_text()
            assert page.locator('.mode[data-mode="4"]').is_disabled()
            first = float(page.locator('#v-cable_length_m').inner_text())
            # at R = 10 the recorded cable pays out 10 m a wall second: the page must follow
            page.wait_for_function(f"Number(document.getElementById('v-cable_length_m').textContent) > {first + 5}",
                                   timeout=20000)
            later = float(page.locator('#v-cable_length_m').inner_text())
            assert 100.0 <= first < later <= 160.0
            b.close()
        assert replay.wait(90) == 0, replay.stdout.read()
        out = replay.stdout.read()
        m = re.search(r'published 7500 messages in ([\d.]+) s', out)
        assert m, out
        assert float(m.group(1)) < 30.0, out  # 60 s of bag at R = 10: about 6 s (at R = 1 it would be 60)
    finally:
        if replay is not None and replay.poll() is None:
            replay.kill()
        console.stop()
