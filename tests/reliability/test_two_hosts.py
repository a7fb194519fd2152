"""The airfield split: sim and winch_driver on the "winch computer", estimator, controller and bridge on
the "field laptop", in two network namespaces joined by a veth pair made here (link-local addresses
only inside them), DDS over UDP only (tests/reliability/fastdds_udp_only.xml: no shared memory).
It cycles as on one host; cutting the link mid-cycle makes the winch side go neutral by the driver's
watchdog and the laptop side raise an alarm; after restoring it the operator re-arms with set_mode."""
import json
import os
import shutil
import subprocess
import sys
import time
import uuid

import pytest
from rel_results import record, within

from helpers.procs import Proc, executable

pytestmark = pytest.mark.integration   # ~15 s here (load 2)
HERE = os.path.dirname(__file__)
WINCH_IP, LAPTOP_IP = '169.254.231.1', '169.254.231.2'


def ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check, timeout=20)


@pytest.fixture
def hosts():
    if os.geteuid() != 0 or not shutil.which('ip'):
        pytest.skip('needs root and iproute2 to make network namespaces and a veth pair')
    tag = uuid.uuid4().hex[:6]
    ns = {'winch': f'kwinch{tag}', 'laptop': f'klap{tag}'}
    dev = {'winch': f'vw{tag}', 'laptop': f'vl{tag}'}
    try:
        for n in ns.values():
            ip('netns', 'add', n)
            ip('-n', n, 'link', 'set', 'lo', 'up')
        ip('link', 'add', dev['winch'], 'type', 'veth', 'peer', 'name', dev['laptop'])
        for side, addr in (('winch', WINCH_IP), ('laptop', LAPTOP_IP)):
            ip('link', 'set', dev[side], 'netns', ns[side])
            ip('-n', ns[side], 'addr', 'add', f'{addr}/24', 'dev', dev[side])
            ip('-n', ns[side], 'link', 'set', dev[side], 'up')
        yield ns, dev
    finally:
        for n in ns.values():
            ip('netns', 'del', n, check=False)


class Probe:
    def __init__(self, netns: str, env: dict):
        self.proc = Proc(['ip', 'netns', 'exec', netns, sys.executable, os.path.join(HERE, 'ns_probe.py')],
                         env=env, name=f'probe-{netns}')

    def events(self):
        out = []
        for line in self.proc.output().splitlines():
            if line.startswith('{'):
                try:
                    out.append(json.loads(line))
                except ValueError:
                    pass
        return out

    def first(self, pred, since=0.0):
        for e in self.events():
            if e['mono'] >= since and pred(e):
                return e
        return None


def wait(pred, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        r = pred()
        if r:
            return r
        time.sleep(0.1)
    return pred()


def test_two_hosts_cycle_cut_alarm_and_rearm(hosts):
    from kite_interfaces.msg import ControllerStatus as CS
    ns, dev = hosts
    env = {'FASTDDS_DEFAULT_PROFILES_FILE': os.path.join(HERE, 'fastdds_udp_only.xml'),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    port = 14550

    def node(side, pkg, exe, *params):
        cmd = ['ip', 'netns', 'exec', ns[side], executable(pkg, exe), '--ros-args']
        for p in params:
            cmd += ['-p', p]
        return Proc(cmd, env=env, name=f'{side}-{exe}')
    procs = [node('winch', 'kite_sim', 'sim', 'start_airborne:=true', f'mavlink_url:=udpout:{LAPTOP_IP}:{port}'),
             node('winch', 'kite_winch_driver', 'winch_driver', 'backend:=sim'),
             node('laptop', 'kite_control', 'estimator'),
             node('laptop', 'kite_control', 'controller', 'start_mode:=auto'),
             node('laptop', 'kite_control', 'mavlink_bridge', f'fcu_url:=udpin:0.0.0.0:{port}')]
    winch, laptop = Probe(ns['winch'], env), Probe(ns['laptop'], env)
    procs += [winch.proc, laptop.proc]

    def call(what, arg):
        p = subprocess.run(['ip', 'netns', 'exec', ns['laptop'], sys.executable, os.path.join(HERE, 'ns_probe.py'),
                            'call', what, str(arg)], capture_output=True, text=True, timeout=60,
                           env=dict(os.environ, **env))
        return p.returncode == 0, p.stdout + p.stderr

    def logs():
        return '\n'.join(f'--- {p.name}:\n{p.output()[-1500:]}' for p in procs)
    try:
        # works as on one host: the laptop's controller drives the winch computer's sim
        assert wait(lambda: laptop.first(lambda e: e['topic'] == 'status' and e['mode'] == CS.MODE_AUTO), 180), \
            logs()
        t_auto = time.monotonic()
        assert wait(lambda: winch.first(lambda e: e['topic'] == 'truth' and not e['neutral'], t_auto), 60), logs()
        # cut the cable between the two computers mid-cycle
        t_cut = time.monotonic()
        ip('-n', ns['winch'], 'link', 'set', dev['winch'], 'down')
        neutral = wait(lambda: winch.first(lambda e: e['topic'] == 'truth' and e['neutral'], t_cut), 15)
        assert neutral, logs()
        stale = wait(lambda: winch.first(lambda e: e['topic'] == 'diag' and 'winch_driver' in e['name']
                                         and 'stale' in e['message'].lower(), t_cut), 15)
        assert stale, logs()
        alarm = wait(lambda: laptop.first(lambda e: e['topic'] == 'status' and e['mode'] == CS.MODE_FAULT, t_cut), 20)
        assert alarm, logs()
        diag_alarm = wait(lambda: laptop.first(lambda e: e['topic'] == 'diag' and e['level'] >= 2
                                               and 'controller' in e['name'], t_cut), 20)
        assert diag_alarm, logs()
        # restore; the operator re-arms as the console's Re-arm does: STOP, the driver's re-arm, then AUTO (retried
        # until accepted: discovery and fresh state). The driver's re-arm matters when the cut came in a fast
        # reel-out: the watchdog's neutral (0 V) then brakes the drum past the 29 A peak and the trip latches.
        t_up = time.monotonic()
        ip('-n', ns['winch'], 'link', 'set', dev['winch'], 'up')
        ok, out = call('set_mode', CS.MODE_STOP)
        assert ok, out
        assert wait(lambda: call('estop', 1)[0], 60), logs()
        reply = wait(lambda: (r := call('set_mode', CS.MODE_AUTO)) and r[0] and r, 120)
        assert reply, (call('set_mode', CS.MODE_AUTO), logs())
        t_rearm = time.monotonic()
        again = wait(lambda: winch.first(lambda e: e['topic'] == 'truth' and not e['neutral'], t_rearm), 60)
        assert again, logs()
        crashed = winch.first(lambda e: e['topic'] == 'truth' and e['events'] & 4, t_auto)
        record('two hosts: link cut mid-cycle', reaction='winch: driver watchdog neutral; laptop: controller FAULT '
               f'({alarm["reason"]}); operator STOP, re-arm, AUTO after restore',
               cut_to_neutral_ms=round(within('link cut -> neutral', (neutral['mono'] - t_cut) * 1e3), 1),
               cut_to_laptop_fault_ms=round(within('link cut -> laptop FAULT', (alarm['mono'] - t_cut) * 1e3), 1),
               restore_to_rearmed_s=round(t_rearm - t_up, 1),
               rearm_to_driving_ms=round((again['mono'] - t_rearm) * 1e3, 1), glider_crashed=bool(crashed))
        assert not crashed, logs()
    finally:
        for p in reversed(procs):
            p.stop()
