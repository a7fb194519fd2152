"""MAVLink bridge latency: autopilot message in -> ROS message out, and set-point in -> MAVLink out.

Real processes: the mavlink_bridge node, and in this process a pymavlink autopilot on loopback UDP plus a
ROS watcher. ATTITUDE frames carry their sequence number in `roll`, so each /glider/state is matched to
the frame it came from; latency = watcher arrival - send time (one monotonic clock). Also measured: the
core alone (framing + dispatch, no ROS), and the fuzz throughput. Writes docs/benchmarks/bridge.json.
"""
from __future__ import annotations

import json
import math
import os
import platform
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'tests'))
sys.path.insert(0, os.path.join(ROOT, 'tests', 'bridge'))
os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from autopilot import FakeAutopilot, free_udp_port  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from mavpeer import Wire  # noqa: E402

from kite_common.qos import LATCHED, STREAM  # noqa: E402
from kite_control.mavlink import mavlink  # noqa: E402
from kite_control.mavlink.counters import Counters  # noqa: E402
from kite_control.mavlink.dispatch import BridgeContext, Dispatcher  # noqa: E402
from kite_control.mavlink.framing import FrameParser  # noqa: E402
from kite_interfaces.msg import GliderState, LinkStatus, PitchSetpoint  # noqa: E402

from helpers.procs import start_node, wait_for  # noqa: E402
from helpers.ros import Watcher  # noqa: E402

ROLL_STEP = 1e-5  # rad per sequence number


def pct(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q / 100 * (len(s) - 1))))]


def summary(lat_s):
    ms = [x * 1e3 for x in lat_s]
    return {'n': len(ms), 'p50_ms': round(pct(ms, 50), 3), 'p99_ms': round(pct(ms, 99), 3),
            'max_ms': round(max(ms), 3), 'mean_ms': round(statistics.fmean(ms), 3)}


def bridge_received(w: Watcher, after_s: float) -> int:
    """messages_received from the first /glider/link (1 Hz) that arrives after monotonic time after_s."""
    def fresh():
        with w._lock:
            return next((m.messages_received for t, m in zip(w.arrivals['/glider/link'], w.messages['/glider/link'],
                                                              strict=True) if t > after_s), None)
    wait_for(lambda: fresh() is not None, 5)
    return fresh()


def telemetry_latency(w: Watcher, ap: FakeAutopilot, rate_hz: float, duration_s: float):
    ap.telemetry_on = False
    t_mark = time.monotonic()
    rx0, hb0 = bridge_received(w, t_mark), ap.heartbeats_sent
    sent = {}
    n0 = w.count('/glider/state')
    period = 1.0 / rate_hz
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < duration_s:
        k += 1
        roll = k * ROLL_STEP
        sent[k] = time.monotonic()
        ap.send(ap.mav.attitude_encode(k, roll, 0.1, 0.2, 0, 0, 0))
        next_t = start + k * period
        while time.monotonic() < next_t:
            time.sleep(min(0.0005, max(0.0, next_t - time.monotonic())))
    wait_for(lambda: w.count('/glider/state') >= n0 + k, 5)
    t_end = time.monotonic()
    rx1, hb1 = bridge_received(w, t_end), ap.heartbeats_sent
    decoded_by_bridge = rx1 - rx0 - (hb1 - hb0)  # heartbeats are counted too
    with w._lock:
        pairs = list(zip(w.arrivals['/glider/state'], w.messages['/glider/state'], strict=True))[n0:]
    lat = []
    for t, m in pairs:
        seq = int(round(m.roll_rad / ROLL_STEP))
        if seq in sent and abs(seq * ROLL_STEP - m.roll_rad) < ROLL_STEP / 4:
            lat.append(t - sent.pop(seq))
    out = summary(lat)
    out.update(rate_hz=rate_hz, sent=k, lost_before_ros_watcher=len(sent), decoded_by_bridge=decoded_by_bridge)
    ap.telemetry_on = True
    return out


def setpoint_latency(w: Watcher, ap: FakeAutopilot, n: int = 200):
    """PitchSetpoint published -> SET_ATTITUDE_TARGET with that pitch received by the autopilot."""
    pub = w.node.create_publisher(PitchSetpoint, '/glider/pitch_setpoint', STREAM)
    lat = []
    for i in range(n):
        pitch = math.radians(1 + (i % 20))
        m0 = len(ap.messages('SET_ATTITUDE_TARGET'))
        t0 = time.monotonic()
        pub.publish(PitchSetpoint(pitch_rad=pitch))

        def arrived(m0=m0, pitch=pitch):
            for t, m in ap.messages('SET_ATTITUDE_TARGET')[m0:]:
                w_, x, y, z = m.q
                if abs(math.asin(max(-1, min(1, 2 * (w_ * y - z * x)))) - pitch) < 1e-5:
                    return t
            return None
        if wait_for(lambda a=arrived: a() is not None, 2.0):
            lat.append(arrived() - t0)
        time.sleep(0.03)  # pacing between set-points (> the 20 ms minimum interval), not synchronisation
    w.node.destroy_publisher(pub)
    out = summary(lat)
    out['lost'] = n - len(lat)
    return out


def core_cost(n: int = 20000):
    """Framing + dispatch of ATTITUDE frames in this process (no ROS, no sockets)."""
    wire = Wire()
    frames = [wire.attitude(k) for k in range(n)]
    parser, ctx, d = FrameParser(Counters()), BridgeContext(), Dispatcher()
    t0 = time.perf_counter()
    for f in frames:
        for m in parser.feed(f, end_of_packet=True):
            d.dispatch(m, ctx, 0.0)
    dt = time.perf_counter() - t0
    return {'frames': n, 'us_per_frame': round(dt / n * 1e6, 2)}


def fuzz_throughput():
    from test_fuzz import run_fuzz
    t0 = time.perf_counter()
    sent, decoded, c = run_fuzz(as_datagrams=False, seed=7)
    dt = time.perf_counter() - t0
    return {'bad_frames_in': 100_000, 'valid_in': sent, 'valid_decoded': decoded,
            'valid_decoded_fraction': round(decoded / sent, 5), 'seconds': round(dt, 2),
            'bad_crc': c.bad_crc, 'bad_frames': c.bad_frames, 'unknown_ids': c.unknown_ids}


def headline(r: dict) -> dict:
    keys = ('telemetry_5hz', 'telemetry_50hz', 'telemetry_200hz', 'setpoint')
    out = {k: {f: r[k][f] for f in ('p50_ms', 'p99_ms', 'max_ms', 'n') if f in r[k]} for k in keys if k in r}
    for k in ('telemetry_50hz', 'telemetry_200hz'):
        if k in r and 'lost_before_ros_watcher' in r[k]:
            out[k]['lost'] = r[k]['lost_before_ros_watcher']
    out['load_avg_1min'] = r.get('machine', {}).get('load_avg_1min')
    out['when_utc'] = r.get('when_utc')
    return out


class PymavlinkParser:
    """pymavlink's own robust parser, for comparison: it trusts the length byte of a damaged frame."""

    def __init__(self):
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True

    def feed(self, data, end_of_packet=False):
        return [m for m in (self.rx.parse_buffer(data) or []) if m.get_type() not in ('BAD_DATA',)]


def pymavlink_fuzz():
    from test_fuzz import run_fuzz
    n_bad = 20_000  # pymavlink's parser is slow on damaged bytes: a fifth of the bridge's fuzz run
    sent, decoded, _ = run_fuzz(as_datagrams=False, seed=7, n_bad=n_bad, parser=PymavlinkParser())
    ours_sent, ours_decoded, _ = run_fuzz(as_datagrams=False, seed=7, n_bad=n_bad)
    return {'bad_frames_in': n_bad, 'valid_in': sent, 'valid_decoded': decoded,
            'valid_decoded_fraction': round(decoded / sent, 5),
            'bridge_framer_same_stream_fraction': round(ours_decoded / ours_sent, 5)}


def main() -> int:
    port = free_udp_port()
    node = start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{port}',
                      '-p', 'max_publish_rate_hz:=1000.0')
    w = Watcher('bench_bridge')
    w.subscribe(GliderState, '/glider/state', STREAM)
    w.subscribe(LinkStatus, '/glider/link', LATCHED)
    w.subscribe(DiagnosticArray, '/diagnostics')
    ap = None
    results = {}
    try:
        assert w.wait_for_message('/glider/link', 30) is not None, node.output()
        ap = FakeAutopilot(port, rate_hz=5.0)
        assert w.wait_for_message('/glider/link', 15, lambda m: m.connected) is not None, node.output()
        results['telemetry_5hz'] = telemetry_latency(w, ap, 5.0, 20.0)
        results['telemetry_50hz'] = telemetry_latency(w, ap, 50.0, 20.0)
        results['telemetry_200hz'] = telemetry_latency(w, ap, 200.0, 10.0)
        results['setpoint'] = setpoint_latency(w, ap)
        t_end = time.monotonic()
        wait_for(lambda: w.arrivals['/diagnostics'] and w.arrivals['/diagnostics'][-1] > t_end + 1.0, 5)
        diag = {kv.key: kv.value for m in w.messages['/diagnostics'][-3:] for st in m.status
                if st.name.endswith('mavlink_bridge') for kv in st.values}
        results['bridge_counters'] = {k: diag.get(k) for k in ('messages_received', 'rate_limited', 'bad_crc',
                                                               'bad_frames', 'handler_errors', 'setpoints_sent')}
    finally:
        if ap:
            ap.close()
        w.close()
        node.stop()
    results['core'] = core_cost()
    results['fuzz'] = fuzz_throughput()
    results['fuzz_pymavlink_robust_parser'] = pymavlink_fuzz()
    results['machine'] = {'cpus': os.cpu_count(), 'python': platform.python_version(),
                          'load_avg_1min': round(os.getloadavg()[0], 2)}
    results['compare_against'] = {'servo_frame_ms': 20.0, 'mp2028_telemetry_period_ms': 200.0}
    results['when_utc'] = time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())
    path = os.path.join(ROOT, 'docs', 'benchmarks', 'bridge.json')
    os.makedirs(os.path.dirname(path), exist_ok=True)
    # the machine is shared and its load swings: keep the headline figures of the last runs beside this one
    try:
        with open(path) as f:
            old = json.load(f)
        history = old.get('previous_runs', [])
        history.insert(0, headline(old))
    except (OSError, ValueError, KeyError):
        history = []
    results['previous_runs'] = history[:4]
    with open(path, 'w') as f:
        json.dump(results, f, indent=2)
    print(json.dumps(results, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

