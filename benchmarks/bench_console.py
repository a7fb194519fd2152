"""Console benchmark: /winch/state -> value on the page latency, and the page's CPU at 10 and 20 Hz.

Runs the real console node (a process) and headless Chromium (Playwright); this script publishes
/winch/state itself. Latency: each message carries a unique cable length; the page's DOM mutation
of the cable-length readout (and the next animation frame, when it can be painted) is time-stamped
in the page with the same wall clock as the publish. CPU: Chromium's own per-page main-thread busy
time (CDP Performance TaskDuration), the CPU time of all Chromium processes and of the console
node (/proc), while the page is fed the sensor-rate stream (125 Hz /winch/state, 5 Hz glider,
10 Hz controller status) at the frame rate under test.
Writes docs/benchmarks/console.json. Run from the repo root with env.sh sourced (make bench).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import time
import urllib.request
import uuid

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'tests'))

import rclpy  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

from kite_interfaces.msg import ControllerStatus, GliderState, WinchState  # noqa: E402

from helpers.procs import start_node, wait_for  # noqa: E402

CHROMIUM_ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                 '--disable-background-networking', '--disable-component-update', '--disable-sync']
TICK = os.sysconf('SC_CLK_TCK')

OBSERVER = """() => {
  window.__lat = [];
  const el = document.getElementById('v-cable_length_m');
  new MutationObserver(() => {
    const t = performance.timeOrigin + performance.now(), text = el.textContent;
    requestAnimationFrame(() => window.__lat.push([text, t, performance.timeOrigin + performance.now()]));
  }).observe(el, {childList: true, characterData: true, subtree: true});
}"""


def free_port(kind=socket.SOCK_STREAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def proc_cpu_s(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def descendants(pid: int) -> list:
    kids = {}
    for d in os.listdir('/proc'):
        if d.isdigit():
            try:
                with open(f'/proc/{d}/stat') as f:
                    ppid = int(f.read().rsplit(')', 1)[1].split()[1])
                kids.setdefault(ppid, []).append(int(d))
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo.extend(kids.get(p, []))
    return out


def chromium_pid(marker: str) -> int:
    for d in os.listdir('/proc'):
        if d.isdigit():
            try:
                with open(f'/proc/{d}/cmdline', 'rb') as f:
                    if marker.encode() in f.read():
                        return int(d)
            except OSError:
                pass
    raise RuntimeError('chromium process not found')


def tree_cpu_s(pid: int) -> float:
    total = 0.0
    for p in descendants(pid):
        try:
            total += proc_cpu_s(p)
        except OSError:
            pass
    return total


def task_duration(cdp) -> float:
    m = {x['name']: x['value'] for x in cdp.send('Performance.getMetrics')['metrics']}
    return m.get('TaskDuration', 0.0)


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q / 100 * (len(xs) - 1))))]


class GraphBeside:
    """The whole sim graph in AUTO (`kite up --headless`) on a ROS domain of its own: the load the
    laptop carries in the field, without its /winch/state mixing with the benchmark's."""

    def __init__(self, duration_s: float, timeout_s: float = 120.0):
        port = free_port(socket.SOCK_DGRAM)   # the graph's own MAVLink link, not the default 14550 another run may hold
        env = dict(os.environ, ROS_DOMAIN_ID=str((int(os.environ['ROS_DOMAIN_ID']) + 50) % 100 + 100))
        self.proc = subprocess.Popen(
            [shutil.which('kite') or 'kite', 'up', '--profile', 'sim', '--headless', '--mode', 'auto',
             '--console-port', '0', '--duration', str(duration_s),
             '--set', f'sim.mavlink_url=udpout:127.0.0.1:{port}',
             '--set', f'mavlink_bridge.fcu_url=udpin:127.0.0.1:{port}'],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines = []
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            if 'press Ctrl-C to stop' in line:
                return
        self.stop()
        raise RuntimeError('kite up did not come up:\n' + ''.join(self.lines[-30:]))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def run(frame_rate_hz: float, latency_s: float, cpu_s: float, node) -> dict:
    port = free_port()
    console = start_node('kite_control', 'console', '-p', f'port:={port}', '-p', f'frame_rate_hz:={frame_rate_hz}')
    winch = node.create_publisher(WinchState, '/winch/state', 50)
    glider = node.create_publisher(GliderState, '/glider/state', 10)
    status = node.create_publisher(ControllerStatus, '/controller/status', 10)
    url = f'http://127.0.0.1:{port}/'

    def up():
        try:
            return urllib.request.urlopen(url, timeout=2).status == 200
        except OSError:
            return False
    assert wait_for(up, 30), console.output()
    marker = f'--kite-bench={uuid.uuid4().hex}'
    result = {'frame_rate_hz': frame_rate_hz}
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path='/usr/bin/chromium', args=CHROMIUM_ARGS + [marker])
        ctx = b.new_context(viewport={'width': 1366, 'height': 768}, bypass_csp=True)
        page = ctx.new_page()
        page.goto(url)
        page.wait_for_function('window.kiteConsole && kiteConsole.connected', timeout=30000)
        page.evaluate(OBSERVER)
        cdp = ctx.new_cdp_session(page)
        cdp.send('Performance.enable')
        # 1. latency: /winch/state at 10 Hz, each with a unique length
        sent = {}
        k = 0
        t_end = time.time() + latency_s
        while time.time() < t_end:
            k += 1
            m = WinchState(estimator='bench', cable_length_m=100.0 + k + 0.25, valid=True)
            m.header.stamp = node.get_clock().now().to_msg()
            sent[f'{100.0 + k + 0.25:.2f}'] = time.time()
            winch.publish(m)
            rclpy.spin_once(node, timeout_sec=0.0)
            time.sleep(max(0.0, 0.1 - (time.time() % 0.1)))
        page.wait_for_timeout(500)
        shown = page.evaluate('window.__lat')
        dom = [(t - sent[text] * 1000.0) for text, t, _ in shown if text in sent]
        paint = [(t2 - sent[text] * 1000.0) for text, _, t2 in shown if text in sent]
        seen = len({text for text, _, _ in shown if text in sent})
        result.update({'messages': len(sent), 'values_seen': seen,
                       'latency_dom_ms': {'p50': round(statistics.median(dom), 1), 'p99': round(pct(dom, 99), 1),
                                          'max': round(max(dom), 1)},
                       'latency_paint_ms': {'p50': round(statistics.median(paint), 1),
                                            'p99': round(pct(paint, 99), 1), 'max': round(max(paint), 1)}})
        # 2. CPU while fed the sensor-rate stream
        bpid = chromium_pid(marker)
        c0, b0, n0, w0, f0 = task_duration(cdp), tree_cpu_s(bpid), proc_cpu_s(console.pid), time.time(), \
            page.evaluate('kiteConsole.frames')
        i = 0
        t_next = time.time()
        while time.time() - w0 < cpu_s:
            i += 1
            m = WinchState(estimator='bench', cable_length_m=200.0 + 0.01 * i, cable_speed_mps=2.0,
                           tension_n=150.0, main_current_a=-12.0, battery_voltage_v=24.0, valid=True)
            winch.publish(m)
            if i % 25 == 0:
                glider.publish(GliderState(pitch_rad=0.3, airspeed_mps=22.0, relative_altitude_m=100.0))
            if i % 12 == 0:
                status.publish(ControllerStatus(mode=4, mode_name='AUTO'))
            t_next += 1 / 125.0
            time.sleep(max(0.0, t_next - time.time()))
        wall = time.time() - w0
        frames = page.evaluate('kiteConsole.frames') - f0
        result.update({
            'cpu_window_s': round(wall, 1), 'frames_per_s': round(frames / wall, 1),
            'winch_state_rate_hz': round(i / wall, 1),
            'page_main_thread_busy_pct': round(100 * (task_duration(cdp) - c0) / wall, 1),
            'chromium_all_processes_cpu_pct': round(100 * (tree_cpu_s(bpid) - b0) / wall, 1),
            'console_node_cpu_pct': round(100 * (proc_cpu_s(console.pid) - n0) / wall, 1),
        })
        b.close()
    console.stop()
    node.destroy_publisher(winch)
    node.destroy_publisher(glider)
    node.destroy_publisher(status)
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--latency-s', type=float, default=30.0)
    ap.add_argument('--cpu-s', type=float, default=30.0)
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'benchmarks', 'console.json'))
    ap.add_argument('--no-graph', action='store_true',
                    help='without the sim graph running beside the console on its own ROS domain')
    args, _unknown = ap.parse_known_args()   # make bench passes every benchmark the same arguments
    os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    graph = None if args.no_graph else GraphBeside(2 * (args.latency_s + args.cpu_s) + 180)
    rclpy.init()
    node = rclpy.create_node('bench_console_publisher')
    try:
        load_start = os.getloadavg()[0]
        runs = [run(10.0, args.latency_s, args.cpu_s, node), run(20.0, args.latency_s, args.cpu_s, node)]
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if graph is not None:
            graph.stop()
    out = {'benchmark': 'console', 'when_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()),
           'graph_beside': graph is not None, 'load_average_1min_at_start': round(load_start, 2),
           'load_average_1min_at_end': round(os.getloadavg()[0], 2), 'cpus': os.cpu_count(), 'runs': runs,
           'compare': {'servo_frame_ms': 20.0, 'thesis_sampling_hz': 10.0, 'mp2028_telemetry_hz': 5.0}}
    path = args.out
    with open(path, 'w') as f:
        json.dump(out, f, indent=2)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
