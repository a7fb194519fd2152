"""Benchmarks of recording and replay -> docs/benchmarks/bag.json (numbers for docs/perf/bag.md).

1. replay throughput: `kite replay --rate 0` of a 20,000-message bag of /winch/sensors, messages/s,
   with one subscriber counting what arrives;
2. recorder CPU: the recorder process's CPU time while a publisher sends WinchSensors at 500, 1000
   and 2000 messages/s, as % of one core per 1,000 messages/s; drops counted by sequence;
3. the acceptance run: `kite up --profile sim --headless --record DIR --mode auto` for --duration
   (default 600 s): sequence numbers and counters against what the bag holds (no drops), the bag
   read by rosbags with its own definitions, summary and CRCs verified by the mcap library;
4. replay drives the estimator: that bag's /winch/sensors replayed at R = 10 into a fresh estimator
   node, its /winch/state recorded, and compared with the recorded /winch/state byte for byte;
5. identification through the graph (kite up --profile identify-sim, the Figure 9.3 sequence);
6. recorder memory (only with --memory-s S): the recorder's RSS while a publisher sends ~400 msgs/s
   over 19 topics for S s (the 10-minute acceptance: --memory-s 600).

Run from the repository root with env.sh sourced: python benchmarks/bench_bag.py [--duration S]
(default 120 s, about 5 minutes in all; the 10-minute acceptance run: --duration 600).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT_JSON = os.path.join(ROOT, 'docs', 'benchmarks', 'bag.json')
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('PYTHONUNBUFFERED', '1')
KITE = shutil.which('kite') or 'kite'
SENSORS = 'kite_interfaces/msg/WinchSensors'


def exe(pkg, name):
    from ament_index_python.packages import get_package_prefix
    return os.path.join(get_package_prefix(pkg), 'lib', pkg, name)


def cpu_s(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait(pred, timeout_s, poll=0.05):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(poll)
    return pred()


def decode_all(path):
    """(bag, typestore) with the bag's own definitions (rosbags, no rclpy)."""
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.msg import get_types_from_msg

    from kite_control.bag.mcap_reader import open_bag
    bag = open_bag(path)
    store = get_typestore(Stores.EMPTY)
    for f in bag.files:
        for n, text in f.schemas().items():
            store.register(get_types_from_msg(text, n))
    return bag, store


# --- 1. replay throughput --------------------------------------------------------------------
def bench_replay(tmp: str, n: int = 20000) -> dict:
    import rclpy
    from rclpy.node import Node
    from rclpy.serialization import serialize_message

    from kite_control.bag.mcap_writer import BagWriter, qos_profile_dict, qos_yaml
    from kite_control.bag.storage import TopicInfo
    from kite_interfaces.msg import WinchSensors
    folder = os.path.join(tmp, 'replay_src')
    w = BagWriter(folder)
    w.create_topic(TopicInfo('/winch/sensors', SENSORS, 'cdr', qos_yaml([qos_profile_dict(depth=50)])))
    for k in range(n):
        w.write('/winch/sensors', serialize_message(WinchSensors(encoder_events=k, encoder_count=k)),
                k * 8_000_000)
    w.close()
    rclpy.init()
    node = Node('bench_replay_sink')
    got = []
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    node.create_subscription(WinchSensors, '/winch/sensors', lambda m: got.append(m.encoder_events),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    proc = subprocess.Popen([KITE, 'replay', folder, '--rate', '0', '--wait-for-subscribers', '20'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    end = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    for _ in range(200):
        rclpy.spin_once(node, timeout_sec=0.01)
    out = proc.stdout.read()
    node.destroy_node()
    rclpy.shutdown()
    import re
    m = re.search(r'published (\d+) messages in ([\d.]+) s', out)
    published, wall = int(m.group(1)), float(m.group(2))
    return {'messages': published, 'wall_s': wall, 'messages_per_s': published / wall,
            'received_by_subscriber': len(set(got)), 'in_order': got == sorted(got)}


# --- 2. recorder CPU ------------------------------------------------------------------------
PUBLISHER = r'''
import sys, time, rclpy
from rclpy.node import Node
from kite_common.qos import STREAM
from kite_interfaces.msg import WinchSensors
rate, dur = float(sys.argv[1]), float(sys.argv[2])
ntop = int(sys.argv[3]) if len(sys.argv) > 3 else 1
names = ['/bench/sensors'] + [f'/bench/sensors{i}' for i in range(1, ntop)]
rclpy.init(); n = Node('bench_pub'); pubs = [n.create_publisher(WinchSensors, t, STREAM) for t in names]
while any(n.count_subscribers(t) == 0 for t in names): rclpy.spin_once(n, timeout_sec=0.05)
time.sleep(1.0)
t0 = time.monotonic(); k = 0
while time.monotonic() - t0 < dur:
    due = int((time.monotonic() - t0) * rate)
    while k < due:
        pubs[k % ntop].publish(WinchSensors(encoder_events=k)); k += 1
    time.sleep(0.002)
print('SENT', k, time.monotonic() - t0, flush=True)
time.sleep(1.0)
'''


def bench_recorder_cpu(tmp: str, rates=(500, 1000, 2000), dur_s: float = 20.0, pauses=(0.01, 0.0)) -> dict:
    """The recorder at the default wake_pause_s and at 0 (a wake-up per message, rclpy's executor as is),
    each rate measured with both, one after the other."""
    rows = []
    for rate in rates:
        for pause in pauses:
            rows.append(_recorder_cpu_row(tmp, rate, dur_s, pause))
            print('  ', rows[-1], flush=True)
    return {'duration_s': dur_s, 'rows': rows}


def _recorder_cpu_row(tmp: str, rate: float, dur_s: float, pause: float) -> dict:
    name = f'cpu{rate}-{pause}'
    rec = subprocess.Popen([exe('kite_control', 'recorder'), '--ros-args', '-p', f'output_dir:={tmp}',
                            '-p', f'bag_name:={name}', '-p', 'topics:=/bench/sensors', '-p', f'wake_pause_s:={pause}'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(0.5)
    pub = subprocess.Popen([sys.executable, '-c', PUBLISHER, str(rate), str(dur_s)], stdout=subprocess.PIPE,
                           text=True)
    # CPU over the publishing window only (after discovery)
    wait(lambda: False, 3.0)
    c0, t0 = cpu_s(rec.pid), time.monotonic()
    pub.wait(dur_s + 60)
    c1, t1 = cpu_s(rec.pid), time.monotonic()
    out = pub.stdout.read()
    sent = int(out.split()[1]) if out.startswith('SENT') else 0
    rec.send_signal(signal.SIGINT)
    rec.wait(30)
    bag, store = decode_all(os.path.join(tmp, name))
    seqs = [store.deserialize_cdr(m.data, m.type).encoder_events for m in bag.messages()]
    gaps = int(np.sum(np.diff(seqs) != 1)) if len(seqs) > 1 else 0
    core = (c1 - c0) / (t1 - t0)
    return {'rate_msgs_per_s': rate, 'wake_pause_s': pause, 'sent': sent, 'recorded': len(seqs),
            'recorded_from_first': (seqs[-1] - seqs[0] + 1) if seqs else 0, 'sequence_gaps': gaps,
            'recorder_cpu_core_fraction': core, 'cpu_percent_per_1000_msgs_per_s': 100 * core / (rate / 1000),
            'load_avg': os.getloadavg()}


def bench_writers(tmp: str, n: int = 20000, reps: int = 3) -> dict:
    """Our BagWriter against the rosbags library's rosbag2 writer (MCAP, zstd chunks), the same messages
    in the same process, alternating: CPU time per message, the file closed (summary, metadata) included."""
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from kite_control.bag.mcap_writer import BagWriter
    from kite_control.bag.msgdefs import cached_definition
    from kite_control.bag.storage import TopicInfo
    from kite_interfaces.msg import WinchSensors
    msgs = [serialize_message(WinchSensors(encoder_events=k, main_current_a=0.01 * k)) for k in range(n)]
    t0 = time.time_ns()
    stamps = [t0 + k * 1_000_000 for k in range(n)]
    msgdef = cached_definition(SENSORS)
    store = get_typestore(Stores.ROS2_KILTED)
    store.register(get_types_from_msg(msgdef, SENSORS))
    rihs01 = store.hash_rihs01(SENSORS)

    def ours(path):
        bag = BagWriter(path)
        bag.create_topic(TopicInfo('/bench/sensors', SENSORS, 'cdr', ''), msgdef)
        for data, ts in zip(msgs, stamps, strict=True):
            bag.write('/bench/sensors', data, ts, ts)
        bag.close()

    def theirs(path):
        w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        w.open()
        conn = w.add_connection('/bench/sensors', SENSORS, msgdef=msgdef, rihs01=rihs01)
        for data, ts in zip(msgs, stamps, strict=True):
            w.write(conn, ts, data)
        w.close()

    cpu = {'kite_control.bag': [], 'rosbags': []}
    for rep in range(reps):
        for name, fn in (('kite_control.bag', ours), ('rosbags', theirs)):
            path = os.path.join(tmp, f'writers-{name}-{rep}')
            c0 = time.process_time()
            fn(path)
            cpu[name].append((time.process_time() - c0) / n * 1e6)
            shutil.rmtree(path, ignore_errors=True)
    per_msg = {k: float(np.median(v)) for k, v in cpu.items()}
    return {'messages': n, 'reps': reps, 'cpu_us_per_message': cpu, 'median_cpu_us_per_message': per_msg,
            'ratio_ours_to_rosbags': per_msg['kite_control.bag'] / per_msg['rosbags'],
            'load_avg': os.getloadavg()}


# --- 3. the acceptance run ------------------------------------------------------------------
def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def bench_up(tmp: str, duration_s: float) -> dict:
    port = free_udp_port()
    folder = os.path.join(tmp, 'up')
    cmd = [KITE, 'up', '--profile', 'sim', '--headless', '--record', folder, '--duration', str(duration_s),
           '--mode', 'auto', '--console-port', '0', '--startup-timeout', '90',
           '--set', f'sim.mavlink_url=udpout:127.0.0.1:{port}',
           '--set', f'mavlink_bridge.fcu_url=udpin:127.0.0.1:{port}']
    watch = RawWatch(WATCHED)
    t0 = time.monotonic()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=duration_s + 300)
    finally:
        seen = watch.close()
    wall = time.monotonic() - t0
    bags = [os.path.join(folder, d) for d in os.listdir(folder)] if os.path.isdir(folder) else []
    result = {'duration_s': duration_s, 'wall_s': wall, 'exit_code': proc.returncode, 'bag': bags[0] if bags else None,
              'stdout_tail': proc.stdout[-1500:]}
    if not bags:
        return result
    bag_path = bags[0]
    result.update(check_bag(bag_path))
    result['independent_subscriber_vs_bag'] = compare_with_watch(bag_path, seen)
    return result


# Topics at the default rates, with their types: an independent raw subscriber in this process
# keeps a hash of every message it gets; any it got inside the recorded window that the bag lacks
# was dropped by the recorder (the subscriber's own losses cannot cause a false alarm).
WATCHED = {'/winch/sensors': 'WinchSensors', '/winch/state': 'WinchState', '/winch/command': 'WinchCommand',
           '/hw/encoder': 'HwEncoder', '/hw/analog': 'HwAnalog', '/hw/servo': 'HwServo', '/sim/truth': 'SimTruth',
           '/controller/status': 'ControllerStatus', '/glider/state': 'GliderState'}


class RawWatch:
    def __init__(self, topics):
        import threading

        import rclpy
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        import kite_interfaces.msg as km
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, args=[])
        self.node = Node('bench_raw_watch', context=self.ctx)
        self.seen = {t: [] for t in topics}
        qos = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        for topic, typ in topics.items():
            self.node.create_subscription(getattr(km, typ), topic,
                                          lambda data, t=topic: self.seen[t].append((time.time_ns(), hash(data))),
                                          qos, raw=True)
        from rclpy.executors import SingleThreadedExecutor
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.running:
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join(5)
        self.node.destroy_node()
        import rclpy
        rclpy.shutdown(context=self.ctx)
        return self.seen


def compare_with_watch(bag_path, seen) -> dict:
    from kite_control.bag.mcap_reader import open_bag
    bag = open_bag(bag_path)
    in_bag = {t: [] for t in seen}
    for m in bag.messages(list(seen)):
        in_bag[m.topic].append((m.log_time_ns, hash(m.data)))
    out = {}
    for topic, got in seen.items():
        rec = in_bag[topic]
        if not rec or not got:
            out[topic] = {'watcher': len(got), 'bag': len(rec)}
            continue
        lo, hi = rec[0][0] + 500_000_000, rec[-1][0] - 500_000_000  # inside the recorded window, 0.5 s margin
        inside = [h for t, h in got if lo <= t <= hi]
        bag_hashes = {h for _t, h in rec}
        out[topic] = {'watcher': len(got), 'bag': len(rec), 'watcher_inside_window': len(inside),
                      'missing_from_bag': sum(1 for h in inside if h not in bag_hashes)}
    return out


def check_bag(bag_path: str) -> dict:
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from rosbags.typesys.msg import get_types_from_msg
    out = {}
    counts, decoded_ok, decode_errors = {}, 0, 0
    seq = {'/winch/command': [], '/winch/sensors': [], '/hw/encoder': []}
    stamps = {}
    from pathlib import Path
    with AnyReader([Path(bag_path)]) as r:
        store = get_typestore(Stores.EMPTY)
        for c in r.connections:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        for c, _t, raw in r.messages():
            try:
                m = store.deserialize_cdr(raw, c.msgtype)
                decoded_ok += 1
            except Exception:
                decode_errors += 1
                continue
            counts[c.topic] = counts.get(c.topic, 0) + 1
            if c.topic == '/winch/command':
                seq[c.topic].append(m.sequence)
            elif c.topic == '/winch/sensors':
                seq[c.topic].append(m.encoder_events)
            elif c.topic == '/hw/encoder':
                seq[c.topic].append(m.event_time_s)
            if c.topic in ('/winch/sensors', '/winch/state'):
                stamps.setdefault(c.topic, []).append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
    out['topics'] = counts
    out['messages'] = decoded_ok
    out['rosbags_decode_errors'] = decode_errors
    gaps = {}
    for topic, values in seq.items():
        if len(values) < 2:
            gaps[topic] = None
            continue
        v = np.array(values)
        if topic == '/hw/encoder':  # events every 8 ms of device time while the motor turns
            gaps[topic] = {'non_increasing': int(np.sum(np.diff(v) <= 0))}
        else:
            d = np.diff(v)
            gaps[topic] = {'first': int(v[0]), 'last': int(v[-1]), 'recorded': len(v),
                           'expected_between_first_and_last': int(v[-1] - v[0] + 1),
                           'missing': int(np.sum(d[d > 1] - 1)),
                           'repeated_or_backwards': int(np.sum(d < 1))}
    out['sequence_check'] = gaps
    ws, st = set(stamps.get('/winch/sensors', [])), set(stamps.get('/winch/state', []))
    out['winch_state_per_sensor_stamp'] = {'sensors': len(ws), 'state': len(st), 'state_without_sensor': len(st - ws)}
    crc = {'files': 0, 'summary_message_count': 0}
    for name in sorted(os.listdir(bag_path)):
        if name.endswith('.mcap'):
            with open(os.path.join(bag_path, name), 'rb') as f:
                reader = make_reader(f, validate_crcs=True)
                crc['summary_message_count'] += reader.get_summary().statistics.message_count
                crc['messages_read_crc_checked'] = crc.get('messages_read_crc_checked', 0) + sum(
                    1 for _ in reader.iter_messages())
                crc['files'] += 1
    out['mcap'] = crc
    return out


# --- 4. replay drives the estimator ---------------------------------------------------------
def bench_replay_estimator(tmp: str, bag_path: str) -> dict:
    from kite_control.bag.mcap_reader import open_bag
    from kite_tools.analysis.compare import compare_states
    out_dir = os.path.join(tmp, 'replayed')
    est = subprocess.Popen([exe('kite_control', 'estimator'), '--ros-args', '-r', '__node:=estimator'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rec = subprocess.Popen([exe('kite_control', 'recorder'), '--ros-args', '-p', f'output_dir:={out_dir}',
                            '-p', 'bag_name:=b', '-p', 'topics:=/winch/state'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    n_sensors = sum(t.message_count for t in open_bag(bag_path).topics() if t.name == '/winch/sensors')
    folder = os.path.join(out_dir, 'b')
    try:
        # the recorder has subscribed to the estimator's output once its channel is in the file
        wait(lambda: os.path.exists(os.path.join(folder, 'b_0.mcap'))
             and os.path.getsize(os.path.join(folder, 'b_0.mcap')) > 200, 60)
        rp = subprocess.run([KITE, 'replay', bag_path, '--rate', '10', '--topics', '/winch/sensors',
                             '--wait-for-subscribers', '30'], capture_output=True, text=True, timeout=900)
        # every answer is in (the replay waits 1 s at the end; the queue drains after that)
        wait(lambda: False, 3.0)
    finally:
        for p in (rec, est):
            p.send_signal(signal.SIGINT)
            p.wait(30)
    c = compare_states(bag_path, folder)
    return dict(c.as_dict(), replay_stdout=rp.stdout.strip()[-300:], bag_sensors=n_sensors)


# --- 5. identification through the whole path --------------------------------------------------
def bench_identify(tmp: str) -> dict:
    """kite up --profile identify-sim --record, the Figure 9.3 sequence (loaded, tether parted) driven
    by `kite identify --sequence --run`, then `kite identify BAG --json` against the simulator's values."""
    from kite_model.winch import THESIS_WINCH
    folder = os.path.join(tmp, 'identify')
    up = subprocess.Popen([KITE, 'up', '--profile', 'identify-sim', '--record', folder, '--headless',
                           '--duration', '600', '--startup-timeout', '90'], stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    lines = []
    while up.poll() is None:
        line = up.stdout.readline()
        lines.append(line)
        if 'press Ctrl-C' in line:
            break
    run = subprocess.run([KITE, 'identify', '--sequence', '--run', '--loaded', '--sim-release'],
                         capture_output=True, text=True, timeout=300)
    up.send_signal(signal.SIGINT)
    up.wait(120)
    bag = os.path.join(folder, os.listdir(folder)[0])
    res = subprocess.run([KITE, 'identify', bag, '--json'], capture_output=True, text=True, timeout=300)
    if res.returncode != 0:
        return {'run_tail': run.stdout[-300:], 'identify_failed': res.stderr[-600:]}
    got = json.loads(res.stdout)
    m = THESIS_WINCH.main
    truth = {'resistance_ohm': m.resistance_ohm, 'k_e_vs_per_rad': m.k_e_vs_per_rad, 'k_t_nm_per_a': m.k_t_nm_per_a,
             'friction_nms_per_rad': m.friction_nms_per_rad, 'inertia_kgm2': m.inertia_kgm2}
    return {'run_tail': run.stdout[-200:], 'identified': {k: got[k] for k in truth}, 'simulator': truth,
            'error_percent': {k: 100 * (got[k] - v) / v for k, v in truth.items()}, 'quality': got['quality'],
            'notes': got['notes']}


# --- 6. recorder memory ----------------------------------------------------------------------
def rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024
    return float('nan')


def bench_memory(tmp: str, duration_s: float, rate: float = 400.0, topics: int = 19) -> dict:
    """The recorder's RSS every 30 s while ~rate msgs/s arrive over `topics` topics; growth from the
    sample at 60 s (start-up, discovery and the allocator's first arenas done) to the end."""
    rec = subprocess.Popen([exe('kite_control', 'recorder'), '--ros-args', '-p', f'output_dir:={tmp}',
                            '-p', 'bag_name:=memory'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait(lambda: False, 1.0)
    pub = subprocess.Popen([sys.executable, '-c', PUBLISHER, str(rate), str(duration_s), str(topics)],
                           stdout=subprocess.PIPE, text=True)
    samples, t0 = [], time.monotonic()
    while pub.poll() is None:
        samples.append((round(time.monotonic() - t0, 1), round(rss_mb(rec.pid), 2)))
        wait(lambda: pub.poll() is not None, 30.0, poll=0.5)
    out = pub.stdout.read()
    rec.send_signal(signal.SIGINT)
    rec.wait(60)
    bag, _store = decode_all(os.path.join(tmp, 'memory'))
    recorded = sum(t.message_count for t in bag.topics() if t.name.startswith('/bench/'))
    base = next((m for t, m in samples if t >= 60.0), samples[0][1])
    end = samples[-1][1]
    return {'duration_s': duration_s, 'rate_msgs_per_s': rate, 'topics': topics,
            'sent': int(out.split()[1]) if out.startswith('SENT') else 0, 'recorded': recorded,
            'rss_mb_at_60_s': base, 'rss_mb_at_end': end, 'growth_percent_from_60_s': 100 * (end - base) / base,
            'rss_samples_s_mb': samples}


def keep(path: str, keep_dir: str, name: str) -> None:
    if keep_dir and os.path.isdir(path):
        os.makedirs(keep_dir, exist_ok=True)
        shutil.move(path, os.path.join(keep_dir, name))
    else:
        shutil.rmtree(path, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--duration', type=float, default=120.0,
                    help='kite up acceptance run length, s (the 10-minute acceptance: 600)')
    ap.add_argument('--memory-s', type=float, default=0.0,
                    help='also measure the recorder memory over this long, s (the acceptance: 600)')
    ap.add_argument('--identify-runs', type=int, default=1, help='identification runs through the graph')
    ap.add_argument('--keep-bags', default='', metavar='DIR', help='move the recorded bags here instead of deleting')
    ap.add_argument('--skip', nargs='*', default=[], choices=['replay', 'cpu', 'up', 'estimator', 'identify'])
    args = ap.parse_args(argv)
    tmp = tempfile.mkdtemp(prefix='bench-bag-')
    results = {}
    if os.path.exists(OUT_JSON):  # a run updates the parts it measured and keeps the others
        with open(OUT_JSON) as f:
            results = json.load(f)
    machine_key = 'machine_of_partial_run' if args.skip else 'machine'
    results[machine_key] = {'cpus': os.cpu_count(), 'load_avg_at_start': os.getloadavg(), 'skipped': args.skip}
    try:
        if 'replay' not in args.skip:
            results['replay_throughput'] = bench_replay(tmp)
            print('replay:', results['replay_throughput'], flush=True)
        if 'cpu' not in args.skip:
            results['recorder_cpu'] = bench_recorder_cpu(tmp)
            print('recorder cpu:', results['recorder_cpu'], flush=True)
            results['writers_side_by_side'] = bench_writers(tmp)
            print('writers:', results['writers_side_by_side'], flush=True)
        if 'up' not in args.skip:
            results['kite_up_record'] = bench_up(tmp, args.duration)
            print('kite up:', json.dumps({k: v for k, v in results['kite_up_record'].items() if k != 'stdout_tail'}),
                  flush=True)
            bag = results['kite_up_record'].get('bag')
            if bag and 'estimator' not in args.skip:
                results['replay_drives_estimator'] = bench_replay_estimator(tmp, bag)
                print('replay -> estimator:', results['replay_drives_estimator'], flush=True)
        if 'identify' not in args.skip:
            runs = []
            for _ in range(args.identify_runs):
                runs.append(dict(bench_identify(tmp), load_avg=os.getloadavg()))
                print('identify:', runs[-1], flush=True)
                keep(os.path.join(tmp, 'identify'), args.keep_bags, f'identify{len(runs)}')
            results['identify_through_the_graph'] = runs
        if args.memory_s > 0:
            results['recorder_memory'] = bench_memory(tmp, args.memory_s)
            print('memory:', {k: v for k, v in results['recorder_memory'].items() if k != 'rss_samples_s_mb'},
                  flush=True)
    finally:
        results[machine_key]['load_avg_at_end'] = os.getloadavg()
        keep(os.path.join(tmp, 'up'), args.keep_bags, 'up')
        os.makedirs(os.path.dirname(OUT_JSON), exist_ok=True)
        with open(OUT_JSON, 'w') as f:
            json.dump(results, f, indent=2, default=str)
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'wrote {OUT_JSON}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
