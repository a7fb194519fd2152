"""The hardware dead-man across processes (issue 19, item 1 and its acceptance): the driver on the phidget
backend with the fake phidget22 (FAKE_PHIDGET22_BENCH: the prototype's boards at rest), each servo command
mirrored to a device process (fake_phidget22/device.py) that runs the board's failsafe timer -- a SIGKILL of
the driver leaves it running, as a USB board would. And a board that refuses the failsafe, on the field
profile, keeps the driver from activating with the reason named."""
import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from seam import command_publisher_cmd  # noqa: E402

from helpers.procs import Proc, free_udp_port, kite_cli, start_node, wait_for  # noqa: E402

pytestmark = pytest.mark.integration
HERE = os.path.dirname(os.path.abspath(__file__))
FRAME_S, FAILSAFE_S = 0.02, 0.15
LOAD_S = 0.05     # the device process's own scheduling on this shared machine (its loop ticks at 1 ms)


def fake_env(**extra):
    path = os.pathsep.join([HERE, os.environ.get('PYTHONPATH', '')])
    return dict(PYTHONPATH=path, FAKE_PHIDGET22_BENCH='1', **extra)


def read_log(path):
    with open(path, encoding='utf-8') as f:
        return [json.loads(line) for line in f if line.strip()]


def test_sigkill_of_the_driver_leaves_the_board_to_disengage_within_the_failsafe_time(tmp_path):
    sock, log = str(tmp_path / 'servo.sock'), str(tmp_path / 'servo.log')
    device = Proc([sys.executable, os.path.join(HERE, 'fake_phidget22', 'device.py'), sock, log], name='device')
    publisher = None
    try:
        assert wait_for(lambda: os.path.exists(log) and read_log(log), 10.0), device.output()
        driver = start_node('kite_winch_driver', 'winch_driver', '-p', 'backend:=phidget', '-p',
                            'phidget_library:=fake_phidget22', '-p', f'hardware_failsafe_s:={FAILSAFE_S}',
                            '-p', 'require_hardware_failsafe:=true', env=fake_env(FAKE_PHIDGET22_DEVICE=sock))
        publisher = Proc(command_publisher_cmd(6.0, 0.0), name='cmd_publisher')

        def driving():
            return any(e['what'] == 'target' and (e['value'] or 0) > 1600.0 for e in read_log(log))
        assert wait_for(driving, 60.0), driver.output()[-3000:]
        enabled = {e['channel']: e['value'] for e in read_log(log) if e['what'] == 'enable_failsafe'}
        assert enabled == {3: 150, 4: 150}, enabled
        driver.signal(signal.SIGKILL)
        t_kill = time.monotonic()
        assert wait_for(lambda: sum(e['what'] == 'failsafe' for e in read_log(log)) >= 2, 5.0), read_log(log)[-5:]
        fired = {e['channel']: e for e in read_log(log) if e['what'] == 'failsafe'}
        for ch in (3, 4):
            since_kill = fired[ch]['t'] - t_kill
            since_reset = fired[ch]['t'] - fired[ch]['value']['last_reset']
            print(f'channel {ch}: disengaged {1000 * since_kill:.1f} ms after the SIGKILL, '
                  f'{1000 * since_reset:.1f} ms after the last resetFailsafe (failsafe {1000 * FAILSAFE_S:.0f} ms, '
                  f'frame {1000 * FRAME_S:.0f} ms; load {os.getloadavg()[0]:.1f})')
            assert since_kill <= FAILSAFE_S + FRAME_S + LOAD_S
            assert FAILSAFE_S <= since_reset <= FAILSAFE_S + LOAD_S
        last = [e for e in read_log(log) if e['what'] == 'target' and e['channel'] == 3][-1]
        assert last['value'] is None                       # no pulse on the wire: the Sabertooth's timeout stops it
    finally:
        if publisher is not None:
            publisher.stop()
        device.stop()


def test_a_board_refusing_the_failsafe_keeps_the_field_profile_from_activating(tmp_path):
    port = free_udp_port()
    env = dict(os.environ, **fake_env(FAKE_PHIDGET22_FAILSAFE='unsupported'))
    cmd = [kite_cli(), 'up', '--profile', 'field', '--headless', '--console-port', '0', '--startup-timeout', '60',
           '--set', 'winch_driver.phidget_library=fake_phidget22', '--set',
           f'mavlink_bridge.fcu_url=udpin:127.0.0.1:{port}', '--set', 'winch_driver.cable.store_path=',
           '--set', f'console.preflight_report={tmp_path}/preflight.json', '--duration', '5']
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, env=env)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 1, out
    assert 'winch_driver did not configure and activate' in out, out
    folder = re.search(r'node logs in (\S+)', out).group(1)
    with open(os.path.join(folder, 'winch_driver.log'), encoding='utf-8') as f:
        log = f.read()
    assert re.search(r'hardware failsafe OFF: .*refuses RCServo.enableFailsafe', log), log   # said at configure
    reason = re.search(r'activate failed: (.*)', log).group(1)
    print(f'driver: activate failed: {reason}')
    assert 'hardware failsafe not available' in reason and 'refuses RCServo.enableFailsafe' in reason
    assert 'PhidgetException 20 (Operation Not Supported)' in reason and 'AdvancedServo 1061 serial 98473' in reason
