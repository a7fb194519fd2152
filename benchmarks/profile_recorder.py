"""Where the recorder's CPU goes: the recorder under cProfile at a fixed message rate, with its CPU per thread.

  python benchmarks/profile_recorder.py [--rate 1000] [--duration 15] [--wake-pause-s 0.01] [--out rec.prof]

Prints the recorder's CPU (fraction of a core, % per 1,000 msg/s; cProfile's own overhead included), each
thread's CPU from /proc/PID/task, and the top functions by own time. Not part of `make bench`: a tool to
read the cost, docs/perf/bag.md "Recorder CPU" says what it found. Run with env.sh sourced.
"""
from __future__ import annotations

import argparse
import os
import pstats
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bench_bag  # noqa: E402

RECORDER = ("import cProfile; from kite_control.nodes.recorder_node import main; "
            "cProfile.run('main()', {out!r})")


def thread_cpu_s(pid: int) -> list:
    rows = []
    for tid in sorted(os.listdir(f'/proc/{pid}/task'), key=int):
        with open(f'/proc/{pid}/task/{tid}/stat') as f:
            st = f.read()
        fields = st[st.rindex(')') + 2:].split()
        cpu = (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
        rows.append((st[st.index('(') + 1:st.rindex(')')], cpu))
    return [r for r in rows if r[1] > 0]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--rate', type=float, default=1000.0, help='messages per second')
    ap.add_argument('--duration', type=float, default=15.0, help='s of publishing')
    ap.add_argument('--wake-pause-s', type=float, default=0.01, help="the recorder's wake_pause_s")
    ap.add_argument('--out', default=os.path.join(tempfile.gettempdir(), 'recorder.prof'))
    args = ap.parse_args()
    os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 100))
    tmp = tempfile.mkdtemp(prefix='profile-recorder-')
    rec = subprocess.Popen([sys.executable, '-c', RECORDER.format(out=args.out), '--ros-args',
                            '-p', f'output_dir:={tmp}', '-p', 'bag_name:=p', '-p', 'topics:=/bench/sensors',
                            '-p', f'wake_pause_s:={args.wake_pause_s}'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    pub = subprocess.Popen([sys.executable, '-c', bench_bag.PUBLISHER, str(args.rate), str(args.duration)],
                           stdout=subprocess.PIPE, text=True)
    time.sleep(3.0)   # discovery
    c0, t0 = bench_bag.cpu_s(rec.pid), time.monotonic()
    pub.wait(args.duration + 60)
    c1, t1 = bench_bag.cpu_s(rec.pid), time.monotonic()
    threads = thread_cpu_s(rec.pid)
    rec.send_signal(signal.SIGINT)
    rec.wait(30)
    core = (c1 - c0) / (t1 - t0)
    print(f'{pub.stdout.read().strip()}; recorder {core:.3f} of a core, {100 * core / (args.rate / 1000):.1f} % '
          'per 1,000 msg/s (under cProfile)')
    for name, cpu in threads:
        print(f'  thread {name}: {cpu:.2f} s CPU over its life')
    pstats.Stats(args.out).sort_stats('tottime').print_stats(15)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
