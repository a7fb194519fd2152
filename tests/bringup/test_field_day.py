"""docs/field-day.md, every command in its order, against the simulator (issue 19's acceptance).

The profile names are mapped (`field`: a copy of sim.yaml in a temporary folder, so the calibration is
written there; `identify-field`: identify-sim), `kite up` runs in the background with this test's own ports,
and the questions are answered as an operator would: the meters read the simulator's truth (/sim/truth)
and `drum_jam` locks the capstan. The simulator's sensors have zero offsets (main +0.8 A, storage -0.5 A)
and 3 % gain errors until `kite calibrate` removes them; later its encoder is reversed for the polarity
check to name it.
"""
import json
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import time

import pytest

from kite_common.timeutil import stamp_to_s
from kite_interfaces.msg import SimTruth, WinchSensors
from kite_interfaces.srv import Jog, SimFault

from helpers.procs import Proc, free_udp_port, kite_cli, wait_for
from helpers.ros import Watcher

pytestmark = pytest.mark.integration
ROOT = os.path.join(os.path.dirname(__file__), '..', '..')
DOC = os.path.join(ROOT, 'docs', 'field-day.md')
PROFILES = os.path.join(ROOT, 'src', 'kite_control', 'config', 'profiles')
ERRORS = ['sensors.main_current_offset_a=0.8', 'sensors.storage_current_offset_a=-0.5',
          'sensors.main_current_gain=1.03', 'sensors.storage_current_gain=1.03']
# Calm at the winch, as the doc's "nobody on the tether" wants: in wind the ground-start glider lifts off at neutral
# and its braking current hides the offsets (docs/reliability.md, fresh-clone runs).
CALM = ['wind.speed_mps=0.0']
sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', 'driver'))


def doc_commands():
    """The commands of the doc's ```sh blocks, in order (each a `kite` command)."""
    text = open(DOC, encoding='utf-8').read()
    lines = [ln.strip() for block in re.findall(r'```sh\n(.*?)```', text, re.S) for ln in block.splitlines()]
    lines = [ln for ln in lines if ln]
    assert all(ln.startswith('kite ') for ln in lines), [ln for ln in lines if not ln.startswith('kite ')]
    return lines


def free_tcp_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class Day:
    """The doc's commands mapped to the simulator, and what they need: a background graph, the answers."""

    def __init__(self, tmp_path, watcher):
        self.tmp, self.w = tmp_path, watcher
        self.profile = str(tmp_path / 'field.yaml')
        shutil.copy(os.path.join(PROFILES, 'sim.yaml'), self.profile)
        self.bags = str(tmp_path / 'bags')
        self.report = str(tmp_path / 'preflight.json')
        self.console_port = free_tcp_port()
        self.graph = None
        self.ran = []

    def argv(self, cmd):
        args = cmd.split()[1:]
        args = [self.profile if a == 'field' else 'identify-sim' if a == 'identify-field' else a for a in args]
        args = [self.bags if a == 'bags/' else a for a in args]
        if '<bag>' in cmd:
            args = [newest_bag(self.bags) if a == 'bags/<bag>' else a for a in args]
        if args[0] == 'preflight':
            args += ['--report', self.report, '--record-dir', str(self.tmp)]
        if args[:3] == ['identify', '--sequence', '--run']:
            # the tether off the capstan, in the simulator; its storage drum stays on the capstan there, so it
            # steps as a known load (docs/perf/bag.md: how the simulator's identification is run)
            args += ['--loaded', '--sim-release']
        return args

    def up(self, args, extra_errors=()):
        port = free_udp_port()
        extra = ['--headless', '--startup-timeout', '90', '--set', f'sim.mavlink_url=udpout:127.0.0.1:{port}']
        if 'identify-sim' not in args:
            extra += ['--console-port', str(self.console_port),
                      '--set', f'mavlink_bridge.fcu_url=udpin:127.0.0.1:{port}',
                      '--set', f"sim.set=[{', '.join(CALM + ERRORS + list(extra_errors))}]",
                      '--set', f"winch_driver.cable.store_path={self.tmp / 'cable.json'}",
                      '--set', f'console.preflight_report={self.report}', '--set', 'console.require_preflight=true']
        self.stop_graph()
        self.graph = Proc([kite_cli(), *args, *extra], name='kite-up')
        assert wait_for(lambda: 'graph up' in self.graph.output() or not self.graph.alive(), 150), \
            self.graph.output()
        assert 'graph up' in self.graph.output(), self.graph.output()
        assert self.w.wait_for_message('/sim/truth', 30.0)

    def stop_graph(self):
        if self.graph is not None:
            self.graph.signal(signal.SIGINT)
            rc = self.graph.wait(90)
            out = self.graph.output()
            self.graph.stop()
            self.graph = None
            assert rc == 0, out[-3000:]

    def run(self, cmd, stdin='', timeout=180):
        args = self.argv(cmd)
        self.ran.append(cmd)
        if args[0] == 'up':
            self.up(args)
            return None
        # the sequence arms in its first second only: on this loaded machine a stalled publisher latches the driver's
        # command watchdog for the rest (kite identify's behaviour); it runs real-time here, as the graph's nodes do
        rt = ['chrt', '-f', '10'] if args[:3] == ['identify', '--sequence', '--run'] and shutil.which('chrt') else []
        p = subprocess.run([*rt, kite_cli(), *args], input=stdin, capture_output=True, text=True, timeout=timeout)
        print(f'$ {cmd}\n{p.stdout}{p.stderr}')
        return p


def newest_bag(folder):
    bags = sorted((os.path.join(folder, d) for d in os.listdir(folder)), key=os.path.getmtime)
    return bags[-1]


def jam(w, on):
    r = w.call(SimFault, '/sim/inject_fault', SimFault.Request(fault=SimFault.Request.FAULT_DRUM_JAM, active=on), 10.0)
    assert r.success, r.message


def truth_mean(w, field, t0, t1, driven=True):
    """Mean of a /sim/truth current over [t0, t1] (wall stamps), where its drive's voltage is on (driven)."""
    volts = field.replace('current_a', 'voltage_v')
    xs = [getattr(m, field) for m in list(w.messages['/sim/truth']) if t0 <= stamp_to_s(m.header.stamp) <= t1
          and (abs(getattr(m, volts)) > 0.05) == driven]
    assert len(xs) > 20, (field, len(xs))
    return statistics.fmean(xs)


def drive_calibrate(day, cmd):
    """kite calibrate, its questions answered from the simulator: the meters read the truth."""
    w, args = day.w, day.argv(cmd)
    day.ran.append(cmd)
    p = subprocess.Popen([kite_cli(), *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, bufsize=1)
    out, hold_t = [], 0.0
    for line in p.stdout:
        out.append(line)
        if line.startswith(('Zero:', 'Unlock')):
            if line.startswith('Unlock'):
                jam(w, False)
            p.stdin.write('\n')
        elif line.startswith('Battery voltage'):
            p.stdin.write(f"{w.last('/sim/truth').battery_voltage_v:.3f}\n")
        elif line.startswith('Gains:'):
            jam(w, True)                                   # the capstan locked with its pin
            p.stdin.write('\n')
        elif 'gain: holding' in line:
            hold_t = time.time()
        elif 'on the clamp meter' in line:
            which = line.split()[0]
            p.stdin.write(f"{truth_mean(w, f'{which}_current_a', hold_t, time.time()):.4f}\n")
        p.stdin.flush()
    rc = p.wait(60)
    text = ''.join(out)
    print(f'$ {cmd}\n{text}')
    assert rc == 0, text
    return text


def check_calibration(w):
    """The driver's currents against the simulator's truth: at rest, and under load (the capstan locked)."""
    t0 = time.time()
    rest = w.call(Jog, '/winch_driver/jog', Jog.Request(duration_s=2.0, origin='test at rest'), 20.0)
    t1 = time.time()
    assert rest.success, rest.message
    errs = {k: getattr(rest, f'{k}_current_mean_a') - truth_mean(w, f'{k}_current_a', t0, t1, driven=False)
            for k in ('main', 'storage')}
    jam(w, True)
    try:
        t0 = time.time()
        load = w.call(Jog, '/winch_driver/jog', Jog.Request(main_voltage_v=0.25, storage_voltage_v=3.0, duration_s=8.0,
                                                            origin='test under load'), 20.0)
        t1 = time.time()
    finally:
        jam(w, False)
    assert load.success, load.message
    rel = {k: getattr(load, f'{k}_current_mean_a') / truth_mean(w, f'{k}_current_a', t0, t1) - 1.0
           for k in ('main', 'storage')}
    loads = ', '.join(f'{k} {100 * v:+.2f} % (of {getattr(load, f"{k}_current_mean_a"):.2f} A)' for k, v in rel.items())
    print('calibrated: at rest ' + ', '.join(f'{k} {v:+.3f} A' for k, v in errs.items()) + '; under load ' + loads)
    assert all(abs(v) <= 0.1 for v in errs.values()), errs
    assert all(abs(v) <= 0.02 for v in rel.values()), rel


def console_frame(port):
    from websockets.sync.client import connect
    with connect(f'ws://127.0.0.1:{port}/ws', open_timeout=10) as ws:
        while True:
            m = json.loads(ws.recv(timeout=10))
            if m['type'] == 'frame' and m.get('field', {}).get('preflight', {}).get('found') is not None:
                return m['field']


def console_command(port, cmd):
    from websockets.sync.client import connect
    with connect(f'ws://127.0.0.1:{port}/ws', open_timeout=10) as ws:
        ws.send(json.dumps({**cmd, 'id': 7}))
        while True:
            m = json.loads(ws.recv(timeout=20))
            if m['type'] == 'result' and m['id'] == 7:
                return m


def reversed_encoder_is_named_and_arming_refused(day, cmd):
    """A graph of its own whose simulator's encoder counts down while paying out: the check names it."""
    w = day.w
    day.up(day.argv(day.ran[0]), extra_errors=['sensors.encoder_reversed=true'])
    p = day.run(cmd, stdin='y\ny\n')
    day.ran.pop()
    assert p.returncode == 1, p.stdout
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith('polarity jog'))
    assert 'FAIL' in line and 'encoder counts down while the drive pays out: set polarity.encoder_reversed' in line
    from seam import InProcessCommander
    cmd_pub = InProcessCommander(w, main_v=2.0, arm=True)
    try:
        t = time.time()
        assert w.wait_for(lambda: sum(stamp_to_s(m.header.stamp) > t for m in w.messages['/winch/sensors']) > 20, 10)
        late = [m for m in w.messages['/winch/sensors'] if stamp_to_s(m.header.stamp) > t]
        assert all(m.fault_flags & WinchSensors.FAULT_NOT_ARMED and m.main_pulse_us == 1500.0 for m in late)
    finally:
        cmd_pub.on = False
    day.stop_graph()


def test_the_field_day_on_the_simulator(tmp_path):
    w = Watcher('field_day_watcher')
    w.subscribe(SimTruth, '/sim/truth', keep=20000)
    w.subscribe(WinchSensors, '/winch/sensors', keep=3000)
    day = Day(tmp_path, w)
    cmds = doc_commands()
    try:
        day.run(cmds[0])                                                    # kite up --profile field
        p = day.run(cmds[1])                                                # a first look: the zeros show
        assert 'devices                     PASS' in p.stdout and re.search(r'main current at neutral\s+FAIL', p.stdout)
        assert 'winch still at neutral' not in p.stdout, p.stdout      # the check is listed only when it FAILs
        refused = console_command(day.console_port, {'cmd': 'set_mode', 'mode': 1})
        assert not refused['accepted'] and 'pre-flight checklist FAILs' in refused['message'], refused
        text = drive_calibrate(day, cmds[2])                                # kite calibrate
        assert 'wrote ' in text and 'applied to the running driver' in text
        check_calibration(w)
        assert os.path.exists(str(tmp_path / 'field.calibration.yaml'))
        p = day.run(cmds[3], stdin='y\ny\n')                                # kite preflight (the jog)
        assert p.returncode == 0 and 'FAIL' not in p.stdout.split('kite preflight:')[0], p.stdout
        field = console_frame(day.console_port)
        assert field['preflight']['passed'] and field['launch_block'] is None, field
        p = day.run(cmds[4])                                                # kite cable --set 30.0
        assert p.returncode == 0 and 'set to 30.00 m' in p.stdout, p.stdout
        done = console_command(day.console_port, {'cmd': 'set_cable_length', 'length_m': 30.0})   # the console's Set
        assert done['accepted'] and 'set to 30.00 m' in done['message'], done
        p = day.run(cmds[5])                                                # kite cable
        assert p.returncode == 0 and '30.00 m paid out' in p.stdout and 'verified' in p.stdout
        day.run(cmds[6])                                                    # kite up identify (the driver only)
        p = day.run(cmds[7], timeout=240)                                   # kite identify --sequence --run
        assert p.returncode == 0 and 'sequence done' in p.stdout, p.stdout + p.stderr
        day.stop_graph()
        p = day.run(cmds[8])                                                # kite identify bags/<bag>
        r_ohm = float(re.search(r'R\s+= ([0-9.]+) ohm', p.stdout).group(1))
        assert p.returncode == 0 and abs(r_ohm / 0.177 - 1) < 0.1, p.stdout + p.stderr   # Table 5.2: 0.177 ohm
        day.run(cmds[9])                                                    # kite up --profile field --record
        p = day.run(cmds[10])                                               # kite cable --confirm
        assert p.returncode == 0 and 'confirmed' in p.stdout, p.stdout
        p = day.run(cmds[11], stdin='y\ny\n')                               # kite preflight
        assert p.returncode == 0, p.stdout
        day.stop_graph()
        assert os.listdir(day.bags)
        assert day.ran == cmds                                              # every command of the doc, in order
        reversed_encoder_is_named_and_arming_refused(day, cmds[3])
    finally:
        if day.graph is not None:
            day.graph.stop()
        w.close()
