"""Does the sim node keep real time? Run the real `sim` executable under its working load for
--duration seconds (default 600: issue 3's ten minutes) and report the fraction of steps on
schedule (target >= 99.9 %) and the lateness p50/p99, from the node's own step accounting.

The load is what the graph puts on it: a subscriber on every seam topic and /sim/truth, /hw/servo
at the 50 Hz servo frame rate (a slow pulse sweep, so the encoder fires), and a MAVLink ground
station that takes the telemetry and streams the pitch set-point at 5 Hz with its own heartbeat.

Writes docs/benchmarks/sim_node.json. Usage: python benchmarks/bench_sim_node.py [--duration S]
"""
import argparse
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))  # alone on the shared machine
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('MAVLINK20', '1')

import rclpy  # noqa: E402
from ament_index_python.packages import get_package_prefix  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from kite_common.qos import STREAM  # noqa: E402
from kite_interfaces.msg import HwAnalog, HwEncoder, HwServo, SimTruth  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / 'docs' / 'benchmarks' / 'sim_node.json'
TARGET = 0.999


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Load:
    """The graph's side of the seam and the bridge's side of the MAVLink link, in this process."""

    def __init__(self, port: int):
        rclpy.init()
        self.node = rclpy.create_node('bench_sim_node_load')
        self.counts = {'encoder': 0, 'analog': 0, 'truth': 0, 'mavlink': 0}
        self.diag = None
        for kind, topic, key in ((HwEncoder, '/hw/encoder', 'encoder'), (HwAnalog, '/hw/analog', 'analog'),
                                 (SimTruth, '/sim/truth', 'truth')):
            self.node.create_subscription(kind, topic, lambda _m, k=key: self._count(k), STREAM)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.servo = self.node.create_publisher(HwServo, '/hw/servo', STREAM)
        self.t0 = time.monotonic()
        self.node.create_timer(0.02, self._on_servo_frame)
        self.gcs = mavutil.mavlink_connection(f'udpin:127.0.0.1:{port}', source_system=255, source_component=190,
                                              dialect='common')
        self.node.create_timer(0.2, self._on_setpoint)
        self.node.create_timer(0.01, self._on_mavlink)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self._running:
            self.executor.spin_once(timeout_sec=0.05)

    def _count(self, key):
        self.counts[key] += 1

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name.endswith('sim') and any(kv.key == 'steps_scheduled' for kv in status.values):
                self.diag = {kv.key: kv.value for kv in status.values}

    def _on_servo_frame(self):
        # a slow +-150 us sweep of the main drive: the motor turns both ways, the encoder fires
        main = 1500.0 + 150.0 * math.sin(2 * math.pi * (time.monotonic() - self.t0) / 20.0)
        self.servo.publish(HwServo(main_pulse_us=main, storage_pulse_us=1500.0, engaged=True))

    def _on_setpoint(self):
        if self.gcs.mav is None:
            return
        pitch = math.radians(20.0 if int(time.monotonic() - self.t0) // 30 % 2 == 0 else 1.0)
        mask = 0b01000111  # ignore body rates and thrust
        self.gcs.mav.set_attitude_target_send(0, 1, 1, mask, [math.cos(pitch / 2), 0, math.sin(pitch / 2), 0],
                                              0, 0, 0, 0)
        if int((time.monotonic() - self.t0) * 5) % 5 == 0:
            self.gcs.mav.heartbeat_send(6, 8, 0, 0, 0)  # MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID

    def _on_mavlink(self):
        while self.gcs.recv_match(blocking=False) is not None:
            self.counts['mavlink'] += 1

    def close(self):
        self._running = False
        self._thread.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown()
        self.gcs.close()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=600.0, help='seconds of real time to run (default 600)')
    parser.add_argument('--step-period', type=float, default=0.01, help='the node step_period_s (default 0.01)')
    parser.add_argument('--realtime-priority', type=int, default=None,
                        help="the node's realtime_priority (default: the node's own, SCHED_FIFO 10; 0: normal)")
    parser.add_argument('--out', default=str(OUT), help=f'JSON file to write (default {OUT.relative_to(ROOT)})')
    args, _ = parser.parse_known_args()

    port = free_udp_port()
    exe = os.path.join(get_package_prefix('kite_sim'), 'lib', 'kite_sim', 'sim')
    log = tempfile.NamedTemporaryFile(prefix='bench-sim-node-', suffix='.log', delete=False)
    cmd = [exe, '--ros-args', '-p', f'mavlink_url:=udpout:127.0.0.1:{port}', '-p', 'start_airborne:=true',
           '-p', f'step_period_s:={args.step_period}']
    if args.realtime_priority is not None:
        cmd += ['-p', f'realtime_priority:={args.realtime_priority}']
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    load = Load(port)
    try:
        deadline = time.monotonic() + 60.0
        while load.diag is None and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.1)
        if load.diag is None:
            print(Path(log.name).read_text(), file=sys.stderr)
            raise SystemExit('bench_sim_node: the sim node did not report on /diagnostics within 60 s')
        start = dict(load.diag)
        counts0 = dict(load.counts)
        t0 = time.monotonic()
        while time.monotonic() - t0 < args.duration and proc.poll() is None:
            time.sleep(0.5)
        elapsed = time.monotonic() - t0
        counts = {k: load.counts[k] - counts0[k] for k in load.counts}
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            rc = proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            rc = proc.wait(5)
        load.close()
    # the node logs its whole-run schedule on exit; the start-up steps before the load ran are in it
    text = Path(log.name).read_text()
    found = re.findall(r'step schedule: (.*)', text)
    if not found:
        print(text, file=sys.stderr)
        raise SystemExit('bench_sim_node: no step schedule in the node log')
    final = {k: float(v) for k, v in (kv.split('=') for kv in found[-1].split(', '))}
    result = {
        'what': 'sim node real-time stepping under its working load (seam subscribers, 50 Hz servo, MAVLink GCS)',
        'duration_s': round(elapsed, 1),
        'step_period_s': args.step_period,
        'late_threshold_ms': final['late_threshold_ms'],
        'steps_scheduled': int(final['steps_scheduled']),
        'steps_on_schedule': int(final['steps_on_schedule']),
        'steps_late': int(final['steps_late']),
        'steps_missed': int(final['steps_missed']),
        'on_schedule_fraction': final['on_schedule_fraction'],
        'target_on_schedule_fraction': TARGET,
        'meets_target': final['on_schedule_fraction'] >= TARGET,
        'lateness_p50_ms': final['lateness_p50_ms'],
        'lateness_p99_ms': final['lateness_p99_ms'],
        'lateness_max_ms': final['lateness_max_ms'],
        'steps_at_load_start': int(start['steps_scheduled']),
        'node_scheduling': load.diag.get('scheduling') if load.diag else None,
        'longest_callback_ms': {k[:-len('_callback_max_ms')]: float(v) for k, v in load.diag.items()
                                if k.endswith('_callback_max_ms')} if load.diag else None,
        'sim_behind_wall_s_at_end': float(load.diag.get('sim_behind_wall_s', 'nan')) if load.diag else None,
        'published_per_s': {k: round((float(load.diag[key]) - float(start[key])) / elapsed, 1)
                            for k, key in (('encoder', 'encoder_events_published'), ('analog', 'analog_published'),
                                           ('truth', 'truth_published'))} if load.diag else None,
        'mavlink_sent_per_s': round((float(load.diag['mavlink_sent']) - float(start['mavlink_sent'])) / elapsed, 1)
        if load.diag else None,
        'received_by_load_per_s': {k: round(v / elapsed, 1) for k, v in counts.items()},
        'node_exit_code': rc,
        'machine': f'{os.cpu_count()} cores, load average at end {os.getloadavg()[0]:.2f}',
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + '\n')
    print(json.dumps(result, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
