"""Sensor -> command on the wire, measured from outside the project: a plain rclpy subscriber of
/winch/command that takes each command's receive time minus its source_stamp (the stamp of the WinchSensors
reading it was computed from). It uses nothing of this project but the message type. Over every command, and
over the first command computed from each reading (a later one from the same reading means no newer reading came).

    python benchmarks/latency_probe.py [--seconds 20] [--out FILE.json]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

from kite_interfaces.msg import WinchCommand


def percentile(xs: list, q: float) -> float:
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--out', default='')
    ap.add_argument('--fifo-priority', type=int, default=20,
                    help='SCHED_FIFO priority for the probe (the graph runs at 20-30; 0: normal scheduling)')
    a = ap.parse_args()
    if a.fifo_priority > 0:
        try:        # before rclpy starts its threads, which inherit it; a normal process waits behind FIFO ones
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(a.fifo_priority))
        except PermissionError:
            print('latency_probe: no SCHED_FIFO (needs root or CAP_SYS_NICE): figures include scheduling waits',
                  file=sys.stderr)
    rclpy.init()
    node = rclpy.create_node('latency_probe')
    lat_ms, first_ms, count, seen = [], [], [0], set()

    def on_cmd(msg: WinchCommand) -> None:
        count[0] += 1
        src = msg.source_stamp.sec + msg.source_stamp.nanosec * 1e-9
        if src > 0.0:
            lat_ms.append(1000.0 * (node.get_clock().now().nanoseconds * 1e-9 - src))
            if src not in seen:     # the first command computed from this reading: its sensor -> command time
                seen.add(src)
                first_ms.append(lat_ms[-1])

    node.create_subscription(WinchCommand, '/winch/command', on_cmd,
                             QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT))
    end = time.monotonic() + a.seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()
    lat_ms.sort()
    first_ms.sort()
    out = {'commands': count[0], 'with_source_stamp': len(lat_ms), 'window_s': a.seconds,
           'readings_used': len(first_ms)}
    if lat_ms:
        out.update(wire_p50_ms=round(percentile(lat_ms, 0.5), 3), wire_p99_ms=round(percentile(lat_ms, 0.99), 3),
                   wire_max_ms=round(lat_ms[-1], 3),
                   # a command whose reading had been used before waited for a newer one that did not come
                   first_use_p50_ms=round(percentile(first_ms, 0.5), 3),
                   first_use_p99_ms=round(percentile(first_ms, 0.99), 3), first_use_max_ms=round(first_ms[-1], 3))
    text = json.dumps(out)
    if a.out:
        with open(a.out, 'w', encoding='utf-8') as f:
            f.write(text)
    print(text)
    return 0 if lat_ms else 1


if __name__ == '__main__':
    sys.exit(main())
