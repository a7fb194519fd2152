"""`kite up` as the operator runs it: the sim profile with --record --headless comes up, runs its
--duration, stops in the safe order with exit 0 and leaves a bag rosbags reads; a required node
that dies is reported and the graph goes safe (controller STOP and driver e-stop are called)."""
import os
import re
import signal
import subprocess

import pytest
from rosbags.highlevel import AnyReader

from kite_interfaces.srv import EStop, SetMode

from helpers.procs import Proc, free_udp_port, kite_cli, wait_for
from helpers.ros import Watcher

pytestmark = pytest.mark.integration




def test_sim_profile_records_and_exits_0(tmp_path):
    port = free_udp_port()
    cmd = [kite_cli(), 'up', '--profile', 'sim', '--duration', '20', '--record', str(tmp_path), '--headless',
           '--console-port', '0', '--startup-timeout', '60',
           '--set', f'sim.mavlink_url=udpout:127.0.0.1:{port}',
           '--set', f'mavlink_bridge.fcu_url=udpin:127.0.0.1:{port}']
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=150)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert 'graph up' in out and 'headless: no browser opened' in out
    stops = re.findall(r'stopped (\w+) \(exit (-?\d+)\)', out)
    names = [n for n, _ in stops]
    assert names[:2] == ['controller', 'winch_driver'] and names[-1] == 'recorder', out
    bags = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert len(bags) == 1, list(tmp_path.iterdir())
    with AnyReader([bags[0]]) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        n = 0
        for c, _t, raw in r.messages():
            r.deserialize(raw, c.msgtype)
            n += 1
    assert n == sum(counts.values()) > 0
    assert counts.get('/diagnostics', 0) > 5, counts
    # the sim and the driver were running: the hardware seam and the driver's output are in the bag.
    # (/hw/analog, not /hw/encoder: the glider waits on the ground for the operator and the neutral drive
    # brakes the winch, so the encoder, which reports only changes, may rightly stay silent.)
    for topic in ('/hw/analog', '/winch/sensors', '/winch/command'):
        assert counts.get(topic, 0) > 0, (topic, counts)


def test_a_dead_required_node_makes_the_graph_safe(tmp_path):
    profile = tmp_path / 'victim.yaml'
    profile.write_text(f"""
description: two recorders standing in for nodes; one will be killed
nodes:
  - name: victim
    package: kite_control
    executable: recorder
    parameters: {{output_dir: {tmp_path}/a, topics: /nothing}}
  - name: bystander
    package: kite_control
    executable: recorder
    parameters: {{output_dir: {tmp_path}/b, topics: /nothing}}
""")
    calls = []
    w = Watcher('safe_watcher')
    w.node.create_service(SetMode, '/controller/set_mode',
                          lambda req, res: (calls.append(('set_mode', req.mode, req.origin)),
                                            setattr(res, 'accepted', True), res)[-1])
    w.node.create_service(EStop, '/winch_driver/estop',
                          lambda req, res: (calls.append(('estop', req.rearm, req.origin)),
                                            setattr(res, 'success', True), res)[-1])
    up = Proc([kite_cli(), 'up', '--profile', str(profile), '--headless', '--startup-timeout', '60'], name='kite-up')
    try:
        assert wait_for(lambda: 'graph up' in up.output(), 90), up.output()
        pid = int(re.search(r'victim\s+pid (\d+)', up.output()).group(1))
        os.kill(pid, signal.SIGKILL)
        rc = up.wait(60)
        out = up.output()
    finally:
        up.stop()
        w.close()
    assert rc == 1, out
    assert 'victim died' in out
    assert ('set_mode', 0, 'kite up: victim died') in calls, (calls, out)
    assert ('estop', False, 'kite up: victim died') in calls, (calls, out)
    assert 'controller STOP: accepted' in out and 'driver e-stop: done' in out
    assert re.search(r'stopped bystander \(exit 0\)', out), out
