"""The console's Record/Stop buttons drive the recorder's /recorder/record service (std_srvs/SetBool).

Real processes: a console (loopback) and a recorder; the test's watcher publishes the topic being
recorded. Stop finishes the bag (readable by rosbags while the recorder runs on) and the page says
"not recording"; Start opens a new bag and the page shows "REC" with its name.
"""
import os
import sys
import time

import pytest
from rosbags.highlevel import AnyReader

from kite_common.qos import STREAM
from kite_interfaces.msg import WinchCommand

from helpers.procs import start_node, wait_for
from helpers.ros import Watcher

playwright_api = pytest.importorskip('playwright.sync_api')
sys.path.insert(0, os.path.dirname(__file__))
import browser  # noqa: E402

pytestmark = pytest.mark.integration


def test_record_buttons_stop_and_start_the_recorder(tmp_path):
    port = browser.free_port()
    w = Watcher('console_record_watcher')
    pub = w.node.create_publisher(WinchCommand, '/winch/command', STREAM)
    sent = []
    w.node.create_timer(0.01, lambda: (pub.publish(WinchCommand(sequence=len(sent))), sent.append(time.monotonic())))
    rec = start_node('kite_control', 'recorder', '-p', f'output_dir:={tmp_path}', '-p', 'bag_name:=day',
                     '-p', 'topics:=/winch/command')
    console = start_node('kite_control', 'console', '-p', f'port:={port}')
    try:
        assert wait_for(lambda: browser.served(f'http://127.0.0.1:{port}/'), 30), console.output()
        assert w.wait_for(lambda: w.node.count_subscribers('/winch/command') > 0, 30), rec.output()
        with playwright_api.sync_playwright() as p:
            b = browser.launch(p)
            page = browser.new_page(b)
            page.goto(f'http://127.0.0.1:{port}/')
            # the recorder offers its service: the buttons show; it is recording into 'day'
            page.wait_for_function("!document.getElementById('rec-stop').hidden", timeout=30000)
            page.wait_for_function("document.getElementById('rec-state').textContent.startsWith('● REC')"
                                   " && document.getElementById('rec-state').textContent.includes('day')",
                                   timeout=30000)
            page.click('#rec-stop')
            page.wait_for_function("document.getElementById('rec-state').textContent.startsWith('not recording')",
                                   timeout=30000)
            stopped_at = len(sent)
            with AnyReader([tmp_path / 'day']) as r:  # finished while the recorder runs on
                n_day = r.message_count
            assert 0 < n_day <= stopped_at
            page.click('#rec-start')
            page.wait_for_function("document.getElementById('rec-state').textContent.startsWith('● REC')"
                                   " && document.getElementById('rec-state').textContent.includes('day_2')",
                                   timeout=30000)
            b.close()
        assert rec.alive() and console.alive()
    finally:
        console.stop()
        rec.stop()
        w.close()
    with AnyReader([tmp_path / 'day_2']) as r:
        assert r.message_count > 0
