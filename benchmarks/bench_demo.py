"""The demo generates: `kite up --profile sim --mode auto` for 5 minutes, watched from outside.

An rclpy subscriber integrates the sim's true main-drive electrical power (-V*i from /sim/truth, on the sim's
own clock) and counts the controller's completed cycles (/controller/status); at the end a headless Chromium
opens the console and reads its cycle table and energy counter, and takes the README's screenshot
(docs/img/console-auto.png with --screenshot). Writes docs/benchmarks/demo.json. Run from the repo root with
env.sh sourced: python benchmarks/bench_demo.py [--duration 300] [--screenshot]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import socket
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tests'))
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from helpers.procs import Proc, wait_for  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

FIRST_MINUTE_S = 60.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Energy:
    """-V*i of the main drive integrated on the sim's clock (trapezoids between /sim/truth messages)."""

    def __init__(self):
        self.t0 = self.last_t = self.last_p = None
        self.total_j = self.after_first_minute_j = 0.0

    def __call__(self, msg) -> None:
        t, p = msg.sim_time_s, -msg.main_voltage_v * msg.main_current_a
        if self.last_t is not None and t > self.last_t:
            e = 0.5 * (p + self.last_p) * (t - self.last_t)
            self.total_j += e
            if t - self.t0 > FIRST_MINUTE_S:
                self.after_first_minute_j += e
        if self.t0 is None:
            self.t0 = t
        self.last_t, self.last_p = t, p


def console_table(port: int, screenshot: str = '') -> dict:
    from console import browser
    from playwright.sync_api import sync_playwright
    with sync_playwright() as pw:
        b = browser.launch(pw)
        try:
            page = browser.new_page(b)
            page.goto(f'http://127.0.0.1:{port}/')
            page.wait_for_function('window.kiteConsole && kiteConsole.frames > 5', timeout=60000)
            page.wait_for_function("document.querySelectorAll('#cycles tbody tr').length > 0", timeout=30000)
            rows = page.locator('#cycles tbody tr').all_inner_texts()
            out = {'cycle_rows': rows, 'cycle_count_shown': page.locator('#v-cycle_count').inner_text(),
                   'elec_energy_kj_shown': page.locator('#v-elec_energy_kj').inner_text(),
                   'mech_energy_kj_shown': page.locator('#v-mech_energy_kj').inner_text()}
            if screenshot:
                page.screenshot(path=screenshot)
            return out
        finally:
            b.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=300.0)
    ap.add_argument('--screenshot', action='store_true', help='write docs/img/console-auto.png')
    ap.add_argument('--out', default='docs/benchmarks/demo.json')
    a = ap.parse_args()
    from kite_interfaces.msg import ControllerStatus, SimTruth
    port = _free_port()
    energy = Energy()
    w = Watcher('bench_demo')
    w.node.create_subscription(SimTruth, '/sim/truth', energy, 100)
    w.subscribe(ControllerStatus, '/controller/status', keep=10)
    up = Proc([sys.executable, '-m', 'kite_tools.cli.main', 'up', '--profile', 'sim', '--mode', 'auto',
               '--headless', '--console-port', str(port)], name='kite_up')
    t_start, load_before = time.monotonic(), os.getloadavg()
    try:
        if not wait_for(lambda: 'Ctrl-C' in up.output() or not up.alive(), 120):
            raise RuntimeError(f'kite up did not come up:\n{up.output()}')
        if not w.wait_for(lambda: energy.t0 is not None, 60):
            raise RuntimeError('no /sim/truth')
        w.wait_for(lambda: energy.last_t - energy.t0 >= a.duration or not up.alive(), a.duration * 3 + 60)
        status = w.last('/controller/status')
        shot = 'docs/img/console-auto.png' if a.screenshot else ''
        page = console_table(port, shot)
    finally:
        w.close()
        if up.alive():
            os.killpg(up.pid, signal.SIGINT)
            up.wait(60)
        up.stop(5)
    doc = {'what': 'kite up --profile sim --mode auto, watched by /sim/truth, /controller/status and the console page',
           'machine': f'{platform.machine()} {os.cpu_count()} cpu', 'load_average_before': load_before,
           'load_average_after': os.getloadavg(), 'wall_s': time.monotonic() - t_start,
           'sim_time_s': energy.last_t - energy.t0, 'main_elec_generated_j': energy.total_j,
           'main_elec_generated_after_first_minute_j': energy.after_first_minute_j,
           'cycles_completed': int(status.cycle_count) if status else None,
           'mode': status.mode_name if status and hasattr(status, 'mode_name') else (status.mode if status else None),
           'console': page, 'kite_up_exit': up.proc.returncode}
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, 'w', encoding='utf-8') as f:
        json.dump(doc, f, indent=1, default=str)
    print(json.dumps({k: v for k, v in doc.items() if k != 'console'}, indent=1, default=str))
    print('console cycle table:', *page['cycle_rows'], sep='\n  ')
    ok = doc['main_elec_generated_after_first_minute_j'] > 0 and len(page['cycle_rows']) >= 2
    return 0 if ok else 1


if __name__ == '__main__':
    raise SystemExit(main())
