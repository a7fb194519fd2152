"""Acceptance: a fresh estimator fed by `kite replay --rate 10 --topics /winch/sensors` reproduces the
recorded /winch/state bit for bit (CDR bytes, header stamp included: the estimator copies the sensor
message's stamp, it takes nothing from its own receive time or clock).

The recording is a live graph (sim, driver on the sim backend, estimator, controller cycling in AUTO,
MAVLink bridge, recorder) brought up by `kite up`, so the winch really moves and the Kalman filter sees
encoder events, silences and steps. On a loaded machine the live estimator may match the driver a few
readings after the recorder did; those first readings it never saw are skipped with --start-offset.
"""
import signal
import subprocess

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from kite_control.bag.mcap_reader import open_bag
from kite_tools.analysis.compare import compare_states, stamp_key, stamp_s

from helpers.procs import free_udp_port, kite_cli, start_node
from helpers.ros import Watcher

pytestmark = pytest.mark.integration

PROFILE = """\
description: replay acceptance graph (no console)
nodes:
  - {name: sim, package: kite_sim, executable: sim,
     parameters: {scenario: baseline, mavlink_url: 'udpout:127.0.0.1:%(port)d'}}
  - {name: winch_driver, package: kite_winch_driver, executable: winch_driver, lifecycle: true,
     parameters: {backend: sim, autostart: false}}
  - {name: estimator, package: kite_control, executable: estimator, parameters: {}}
  - {name: controller, package: kite_control, executable: controller, parameters: {}}
  - {name: mavlink_bridge, package: kite_control, executable: mavlink_bridge,
     parameters: {fcu_url: 'udpin:127.0.0.1:%(port)d'}}
shutdown_order: [controller, winch_driver]
"""
# the driver's topics too, so that `kite up` need not wait for the recorder to subscribe to the others
TOPICS = ('/winch/sensors /winch/state /diagnostics /hw/servo /winch/battery /winch/joint_states '
          '/winch_driver/transition_event')




def _recorder_count(w) -> int:
    m = w.last('/diagnostics')
    counts = [int(kv.value) for s in (m.status if m else []) if s.name.endswith('recorder')
              for kv in s.values if kv.key == 'messages']
    return max(counts, default=-1)


def test_replayed_sensors_reproduce_the_recorded_states_bit_for_bit(tmp_path):
    profile = tmp_path / 'graph.yaml'
    profile.write_text(PROFILE % {'port': free_udp_port()})
    up = subprocess.run([kite_cli(), 'up', '--profile', str(profile), '--headless', '--mode', 'auto',
                         '--record', str(tmp_path / 'live'), '--duration', '15', '--set', f'recorder.topics={TOPICS}'],
                        capture_output=True, text=True, timeout=120)
    assert up.returncode == 0, up.stdout + up.stderr
    (live,) = list((tmp_path / 'live').iterdir())
    counts = {t.name: t.message_count for t in open_bag(str(live)).topics()}
    assert counts.get('/winch/sensors', 0) > 1000, counts  # ~125 Hz for 15 s
    head, offset_s = _unanswered_head(str(live))
    assert head <= 25, head  # 0.2 s at 125 Hz: the estimator was late on the graph, not deaf
    played = counts['/winch/sensors'] - head

    w = Watcher('replay_estimator_watcher')
    est = start_node('kite_control', 'estimator')
    rec = start_node('kite_control', 'recorder', '-p', f'output_dir:={tmp_path}', '-p', 'bag_name:=replayed',
                     '-p', 'topics:=/winch/state', '-p', 'discovery_period_s:=0.2',
                     '-p', 'queue_depth:=5000')   # the whole 1.5 s burst, should the estimator starve it of CPU
    try:
        w.subscribe(DiagnosticArray, '/diagnostics')
        assert w.wait_for(lambda: any(i.node_name == 'recorder' for i in
                                      w.node.get_subscriptions_info_by_topic('/winch/state')), 30), rec.output()
        play = subprocess.run([kite_cli(), 'replay', str(live), '--rate', '10', '--topics', '/winch/sensors',
                               '--start-offset', f'{offset_s:.6f}', '--wait-for-subscribers', '30'],
                              capture_output=True, text=True, timeout=120)
        assert play.returncode == 0, play.stderr
        assert f'published {played} messages' in play.stdout, play.stdout
        # a deadline for the states to arrive; what is missing, if any, the comparison below says
        w.wait_for(lambda: _recorder_count(w) >= played, 30)
        rec.signal(signal.SIGINT)
        assert rec.wait(20) == 0, rec.output()
    finally:
        w.close()
        est.stop()
        rec.stop()
    replayed = str(tmp_path / 'replayed')
    c = compare_states(str(live), replayed)
    tail = _states_after_the_last_sensor(str(live))
    # the live estimator answered every recorded sensor message, one to one -- but for the graph's last few
    # sensor messages: at the stop the driver exits before DDS has delivered them to the recorder, while the
    # estimator got them and its states were recorded (at most 40 ms of them, after every recorded sensor)
    assert tail <= 5, (tail, c)
    assert c.recorded_states - tail == played and c.sensors_without_state == head, (head, c)
    assert c.recorded_states_unpaired == tail, c
    # and the replayed one reproduced each of those answers exactly
    assert c.replayed_states == played and c.identical == played, (head, c, _replay_gaps(str(live), replayed))


def _replay_gaps(live: str, replayed: str) -> str:
    """Which played readings have no replayed state: at the start (a late match) or scattered (a queue)."""
    answered = {stamp_key(m.data) for m in open_bag(replayed).messages(['/winch/state'])}
    keys = [stamp_key(m.data) for m in open_bag(live).messages(['/winch/sensors'])]
    gaps = [i for i, k in enumerate(keys) if k not in answered]
    return f'{len(gaps)} of {len(keys)} readings unanswered in the replay, first indices {gaps[:40]}'


def _unanswered_head(bag: str):
    """(n, s): the first n recorded /winch/sensors have no recorded /winch/state; s is a start offset
    that skips exactly those (half a reading period before the first answered one)."""
    sensors, answered = [], set()
    for m in open_bag(bag).messages(['/winch/sensors', '/winch/state']):
        if m.topic == '/winch/sensors':
            sensors.append((stamp_key(m.data), m.log_time_ns))
        else:
            answered.add(stamp_key(m.data))
    n = next((i for i, (k, _t) in enumerate(sensors) if k in answered), len(sensors))   # none: the head is all
    if n in (0, len(sensors)):
        return n, 0.0
    return n, ((sensors[n - 1][1] + sensors[n][1]) / 2 - sensors[0][1]) * 1e-9


def _states_after_the_last_sensor(bag: str) -> int:
    """Recorded /winch/state whose stamp is later than every recorded /winch/sensors message's."""
    stamps = {'/winch/sensors': [], '/winch/state': []}
    for m in open_bag(bag).messages(list(stamps)):
        stamps[m.topic].append(stamp_s(stamp_key(m.data)))
    last = max(stamps['/winch/sensors'])
    return sum(1 for t in stamps['/winch/state'] if t > last)
