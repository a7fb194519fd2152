"""E-STOP benchmark: key press in the console page -> neutral pulses at the simulator, over many presses.

The whole graph as real processes (sim with the glider in the air, winch_driver, estimator, controller,
mavlink_bridge, console) and headless Chromium (Playwright). Each press: the operator re-arms and starts
AUTO (two presses each, the server's confirmation), waits a random 0.3-1.3 s while the winch is driven,
then presses Space. Measured: the page's wall clock at the key press (kiteConsole.estopWall) to the first
neutral /sim/truth and the first neutral /hw/servo received here (same host, same wall clock), and the
driver's own figure from its answer (request in -> neutral frame written). Writes docs/benchmarks/estop.json.
Run from the repo root with env.sh sourced (make bench; --estop-presses N).
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import socket
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'tests'))
sys.path.insert(0, os.path.join(ROOT, 'tests', 'console'))

import browser  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

from kite_common.timeutil import stamp_to_s  # noqa: E402
from kite_interfaces.msg import HwServo, SimTruth, WinchSensors  # noqa: E402

from helpers.procs import start_node, wait_for  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

NEUTRAL_US = 1500.0
MODES = (4, 1, 2, 3)       # AUTO (the cable stays between the relay's limits); a refused mode gives way to the next
BOUND_MS = 200.0           # issue 22 item 10: p99 key press -> neutral at the sim


def neutral(main_us: float, storage_us: float, engaged: bool = True) -> bool:
    return (not engaged) or (abs(main_us - NEUTRAL_US) < 1.0 and abs(storage_us - NEUTRAL_US) < 1.0)


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


class Graph:
    """The processes and what this process sees of them (wall receive time, pulses)."""

    def __init__(self):
        self.procs = []
        self.w = Watcher('bench_estop_watcher')
        self.truth, self.servo = [], []
        # (received here, the sender's stamp, pulses): ROS time is the wall clock here, as the page's Date.now()
        self.w.node.create_subscription(SimTruth, '/sim/truth', lambda m: self.truth.append(
            (time.time(), stamp_to_s(m.header.stamp), m.main_pulse_us, m.storage_pulse_us, m.pulses_engaged)), 50)
        self.w.node.create_subscription(HwServo, '/hw/servo', lambda m: self.servo.append(
            (time.time(), stamp_to_s(m.header.stamp), m.main_pulse_us, m.storage_pulse_us, m.engaged)), 50)
        self.w.subscribe(WinchSensors, '/winch/sensors', keep=50)

    def start(self) -> int:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(('127.0.0.1', 0))
            mav = s.getsockname()[1]
        port = browser.free_port()
        self.procs.append(start_node('kite_sim', 'sim', '-p', 'start_airborne:=true',
                                     '-p', f'mavlink_url:=udpout:127.0.0.1:{mav}'))
        # Trip limits widened as in the console e2e test: the benchmark is about the E-STOP, not the trips.
        self.procs.append(start_node('kite_winch_driver', 'winch_driver', '-p', 'main_peak_current_a:=50.0',
                                     '-p', 'main_peak_readings:=25', '-p', 'current_ratio_min:=0.0',
                                     '-p', 'current_ratio_max:=1.0', '-p', 'encoder_stale_s:=5.0'))
        self.procs.append(start_node('kite_control', 'estimator'))
        self.procs.append(start_node('kite_control', 'controller'))
        self.procs.append(start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{mav}'))
        self.procs.append(start_node('kite_control', 'console', '-p', f'port:={port}'))
        services = ('/winch_driver/estop', '/controller/set_mode')
        up = wait_for(lambda: all(s in dict(self.w.node.get_service_names_and_types()) for s in services)
                      and browser.served(f'http://127.0.0.1:{port}/'), 60)
        assert up, 'the graph did not come up: ' + ' | '.join(p.output()[-500:] for p in self.procs)
        return port

    def driving(self) -> bool:
        s = self.truth[-1] if self.truth else None
        return s is not None and not neutral(*s[2:]) and time.time() - s[0] < 0.5

    def estop_latched(self) -> bool:
        m = self.w.last('/winch/sensors')
        return m is None or bool(m.fault_flags & WinchSensors.FAULT_ESTOP)     # NOT_ARMED clears on a drive

    def stop(self):
        for p in reversed(self.procs):
            p.stop(8)
        self.w.close()


def confirm_click(page, selector: str) -> None:
    """Press a server-confirmed button as the operator does: press, and press again while it is armed."""
    page.locator(selector).click()
    page.wait_for_function(f"!document.querySelector('{selector}').classList.contains('pending')", timeout=30000)
    if page.evaluate(f"document.querySelector('{selector}').classList.contains('confirm')"):
        page.locator(selector).click()
        page.wait_for_function(f"!document.querySelector('{selector}').classList.contains('pending')",
                               timeout=30000)


def start_drive(g: Graph, page, deadline_s: float = 60.0) -> int:
    """Re-arm if the driver is latched, then ask for a drive mode until the winch is driven; the mode or 0."""
    deadline, k = time.monotonic() + deadline_s, 0
    while time.monotonic() < deadline and not g.driving():
        if g.estop_latched():
            confirm_click(page, '#rearm')
            g.w.wait_for(lambda: not g.estop_latched(), 3)
            continue
        mode, k = MODES[k % len(MODES)], k + 1
        confirm_click(page, f'.mode[data-mode="{mode}"]')
        if g.w.wait_for(g.driving, 3):
            return mode
    return 0


def first_neutral_after(samples, t0: float):
    """(received, stamp) of the first neutral sample stamped at or after t0, or None."""
    return next(((r, t) for r, t, *pulses in list(samples) if t >= t0 and neutral(*pulses)), None)


def press(g: Graph, page, rng: random.Random) -> dict:
    g.w.wait_for(lambda: False, rng.uniform(0.3, 1.3))       # driven for a while: presses fall anywhere in a frame
    if not g.driving():
        return {'skipped': 'the drive stopped on its own before the press'}
    del g.truth[:-50], g.servo[:-50]                           # the lists stay short: each poll scans them
    page.evaluate('delete kiteConsole.estopWall')
    page.keyboard.press('Space')
    page.wait_for_function('kiteConsole.estopWall !== undefined', timeout=30000)
    pressed = page.evaluate('kiteConsole.estopWall') / 1000.0
    got = g.w.wait_for(lambda: first_neutral_after(g.truth, pressed) and first_neutral_after(g.servo, pressed), 5)
    if not got:
        return {'failed': 'no neutral pulses within 5 s of the press'}
    page.wait_for_function("document.getElementById('reason').textContent.startsWith('E-STOP:')", timeout=30000)
    reply = page.locator('#reason').inner_text()           # the driver says how long it took once it had the request
    at_driver = re.search(r'\(([0-9.]+) ms after the request reached the driver\)', reply)
    (truth_rx, truth_t), (servo_rx, servo_t) = first_neutral_after(g.truth, pressed), first_neutral_after(g.servo,
                                                                                                          pressed)
    return {'truth_ms': (truth_t - pressed) * 1000.0, 'servo_ms': (servo_t - pressed) * 1000.0,
            'truth_received_ms': (truth_rx - pressed) * 1000.0, 'servo_received_ms': (servo_rx - pressed) * 1000.0,
            'driver_ms': float(at_driver.group(1)) if at_driver else None}


def summary(xs) -> dict:
    return {'n': len(xs), 'p50': round(statistics.median(xs), 1), 'p90': round(pct(xs, 90), 1),
            'p99': round(pct(xs, 99), 1), 'max': round(max(xs), 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--estop-presses', type=int, default=100)
    ap.add_argument('--seed', type=int, default=1)
    args, _unknown = ap.parse_known_args()   # make bench passes every benchmark the same arguments
    os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rng = random.Random(args.seed)
    g = Graph()
    presses, t_start = [], time.time()
    try:
        port = g.start()
        with sync_playwright() as p:
            b = browser.launch(p)
            page = browser.new_page(b)
            page.goto(f'http://127.0.0.1:{port}/')
            page.wait_for_function('window.kiteConsole && kiteConsole.connected', timeout=30000)
            for i in range(args.estop_presses):
                mode = start_drive(g, page)
                if not mode:
                    presses.append({'failed': 'the winch was not driven within 60 s: '
                                    + page.locator('#reason').inner_text()})
                    continue
                presses.append({'mode': mode, **press(g, page, rng)})
                print(f'press {i + 1}: {presses[-1]}', flush=True)
            b.close()
    finally:
        g.stop()
    def figures(key):
        return [r[key] for r in presses if key in r]
    truth, servo = figures('truth_ms'), figures('servo_ms')
    out = {'benchmark': 'estop', 'when_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
           'wall_s': round(time.time() - t_start, 1), 'cpus': os.cpu_count(),
           'load_average_1min_at_end': round(os.getloadavg()[0], 2), 'presses': len(presses),
           'measured': len(truth), 'not_measured': [r for r in presses if 'truth_ms' not in r],
           'press_to_neutral_sim_truth_ms': summary(truth) if truth else None,
           'press_to_neutral_hw_servo_ms': summary(servo) if servo else None,
           'press_to_neutral_sim_truth_received_here_ms': summary(figures('truth_received_ms')) if truth else None,
           'press_to_neutral_hw_servo_received_here_ms': summary(figures('servo_received_ms')) if servo else None,
           'driver_request_to_neutral_frame_ms': summary([x for x in figures('driver_ms') if x is not None])
           if truth else None, 'per_press': presses,
           'compare': {'p99_bound_ms': BOUND_MS, 'servo_frame_ms': 20.0, 'sim_truth_period_ms': 20.0}}
    out['p99_within_bound'] = bool(truth) and out['press_to_neutral_sim_truth_ms']['p99'] <= BOUND_MS
    with open(os.path.join(ROOT, 'docs', 'benchmarks', 'estop.json'), 'w') as f:
        json.dump(out, f, indent=2)
    print(json.dumps({k: v for k, v in out.items() if k not in ('not_measured', 'per_press')}, indent=2))
    return 0 if out['p99_within_bound'] and len(truth) == len(presses) else 1


if __name__ == '__main__':
    raise SystemExit(main())
