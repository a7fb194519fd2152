"""Acceptance: a power cut loses nothing the recorder received more than its fsync period before it.

SIGKILL plus dropping the page cache is not a power cut (the kernel writes the cache back first).
Here the recorder runs with powercut/sitecustomize.py, which copies each file as it is at every
fsync and each folder's names at every folder fsync; what a power cut leaves is rebuilt from those
copies alone (powercut_view): bytes only written, and names never made durable, are not in it. The
recorder is SIGKILLed at a random point of its fsync period, and the rebuilt bag is compared with
the file the kernel held at the kill: every message missing from the rebuilt bag must have been
received less than fsync_period_s (2 s, the default) before the cut, plus ALLOWANCE_S for a timer
callback delayed by a loaded 2-core machine. A fault (a controller mode change) fsyncs at once:
with a 30 s period, what came before it survives a cut 0.5 s later.
"""
import json
import os
import random
import signal
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rectools import Publisher

from kite_common.qos import STREAM
from kite_control.bag.mcap_reader import open_bag
from kite_control.bag.recover import recover
from kite_interfaces.msg import ControllerStatus, WinchCommand

from helpers.procs import start_node
from helpers.ros import Watcher

pytestmark = pytest.mark.integration
SHIM = Path(__file__).parent / 'powercut'
PERIOD_S = 2.0      # the recorder's default fsync_period_s
ALLOWANCE_S = 0.3   # the fsync timer's callback late under load


def powercut_view(shadow: Path, bag: Path, out: Path) -> Path:
    """The bag folder as the disk holds it after a power cut: names the folder fsyncs made durable,
    each with its content as of its file's last fsync (empty if never fsynced)."""
    names = {}
    for p in (shadow / 'dirs').glob('*.json'):
        d = json.loads(p.read_text())
        names[d['path']] = d['names']
    assert bag.name in names.get(os.path.realpath(bag.parent), {}), 'the bag folder itself was never made durable'
    view = out / bag.name
    view.mkdir(parents=True)
    for name, inode in names.get(os.path.realpath(bag), {}).items():
        copy = shadow / 'inodes' / str(inode)
        (view / name).write_bytes(copy.read_bytes() if copy.exists() else b'')
    return view


def _received(folder: Path) -> dict:
    """sequence -> receive time (ns since the epoch) of every /winch/command in the bag."""
    from rclpy.serialization import deserialize_message
    bag = open_bag(str(folder))
    return {deserialize_message(m.data, WinchCommand).sequence: m.log_time_ns for m in bag.messages(['/winch/command'])}


def _recorder_value(w, node, key) -> int:
    m = w.last('/diagnostics')
    for s in (m.status if m is not None else []):
        for kv in s.values if s.name == f'/{node}' else []:
            if kv.key == key:
                return int(kv.value)
    return -1


def _cut(tmp_path: Path, w, name: str, period_s: float, before_cut=None):
    """Record /winch/command at 200 Hz, wait until two fsync periods passed (or 2 s of messages), call
    before_cut(), SIGKILL the recorder -> (what the kernel held, what the disk holds, kill time ns)."""
    shadow = tmp_path / f'{name}.shadow'
    env = {'PYTHONPATH': f"{SHIM}{os.pathsep}{os.environ.get('PYTHONPATH', '')}", 'KITE_POWERCUT_DIR': str(shadow)}
    node = f'recorder_{name}'  # one per cut: the diagnostics read are this one's
    rec = start_node('kite_control', 'recorder', '-r', f'__node:={node}', '-p', f'output_dir:={tmp_path}',
                     '-p', f'bag_name:={name}',
                     '-p', 'topics:=/winch/command', '-p', 'nice:=0', '-p', f'fsync_period_s:={period_s}', env=env)
    pub = Publisher(w, '/winch/command', 200.0)
    try:
        assert w.wait_for(lambda: w.node.count_subscribers('/winch/command') > 0, 60), rec.output()
        assert w.wait_for(lambda: _recorder_value(w, node, 'messages') > 400 and
                          (period_s > 10 or _recorder_value(w, node, 'fsyncs') >= 2), 60), rec.output()
        if before_cut:
            before_cut()
        else:
            time.sleep(random.uniform(0.0, period_s))  # the cut lands anywhere in the period
        killed_ns = time.time_ns()
        os.kill(rec.pid, signal.SIGKILL)
        rec.wait(10)
    finally:
        w.node.destroy_timer(pub.timer)
        w.node.destroy_publisher(pub.pub)
        rec.stop()
    kernel = _received(tmp_path / name)
    disk = _received(powercut_view(shadow, tmp_path / name, tmp_path / f'{name}.after_cut'))
    return kernel, disk, killed_ns, tmp_path / f'{name}.after_cut' / name


def test_a_power_cut_loses_nothing_older_than_the_fsync_period(tmp_path):
    w = Watcher('powercut_watcher')
    w.subscribe(DiagnosticArray, '/diagnostics')
    figures = []
    try:
        for k in range(3):
            kernel, disk, killed_ns, view = _cut(tmp_path, w, f'cut{k}', PERIOD_S)
            assert disk and set(disk) <= set(kernel)
            assert sorted(disk) == list(range(min(kernel), min(kernel) + len(disk))), 'the disk holds a prefix'
            lost = [t for s, t in kernel.items() if s not in disk]
            oldest_lost_s = (killed_ns - min(lost)) / 1e9 if lost else 0.0
            newest_kept_s = (killed_ns - max(disk.values())) / 1e9
            figures.append((round(oldest_lost_s, 3), round(newest_kept_s, 3), len(lost)))
            assert oldest_lost_s <= PERIOD_S + ALLOWANCE_S, figures
        # the rebuilt bag is a bag: recover finishes it for ros2 bag and rosbags
        assert any('recovered' in line for line in recover(str(view)))
        assert not open_bag(str(view)).truncated
    finally:
        w.close()
    print(f'power cut, fsync period {PERIOD_S} s: (oldest lost message s before the cut, newest kept, '
          f'messages lost) per cut: {figures}')


def test_a_mode_change_is_fsynced_at_once(tmp_path):
    w = Watcher('powercut_event_watcher')
    w.subscribe(DiagnosticArray, '/diagnostics')
    status = w.node.create_publisher(ControllerStatus, '/controller/status', STREAM)
    marks = {}

    def fault_then_cut():
        status.publish(ControllerStatus(mode=4, mode_name='AUTO'))
        assert w.wait_for(lambda: w.node.count_subscribers('/controller/status') > 0, 30)
        status.publish(ControllerStatus(mode=4, mode_name='AUTO'))  # the recorder has seen AUTO
        time.sleep(0.3)
        marks['fault_ns'] = time.time_ns()
        status.publish(ControllerStatus(mode=6, mode_name='FAULT'))
        time.sleep(0.5)

    try:
        kernel, disk, killed_ns, _view = _cut(tmp_path, w, 'fault', 30.0, fault_then_cut)
    finally:
        w.close()
    # no periodic fsync yet (30 s): only the fault's fsync can have made these durable
    before_fault = [s for s, t in kernel.items() if t < marks['fault_ns'] - 200_000_000]
    assert before_fault and set(before_fault) <= set(disk), (len(before_fault), len(disk))
    print(f'fault fsync: {len(disk)} of {len(kernel)} messages on the disk after a cut '
          f'{(killed_ns - marks["fault_ns"]) / 1e9:.2f} s after the fault')
