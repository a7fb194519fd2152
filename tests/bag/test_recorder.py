"""The recorder as a real process: records topics that appear while it runs, reports its bag on
/diagnostics, finishes the file on SIGINT, and after a SIGKILL the file still yields every message
received more than 1 s before the kill."""
import os
import signal
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rectools import Publisher, _level, _recorder, _seqs
from rosbags.highlevel import AnyReader

from helpers.procs import start_node, wait_for
from helpers.ros import Watcher

pytestmark = pytest.mark.integration


def test_sigkill_loses_at_most_the_last_second(tmp_path):
    w = Watcher('kill_watcher')
    rec = _recorder(tmp_path, 'killed')
    try:
        pub = Publisher(w, '/winch/command')
        assert w.wait_for_node('recorder', 30), rec.output()
        # wait until the recorder has subscribed and has been writing for a while
        assert w.wait_for(lambda: w.node.count_subscribers('/winch/command') > 0, 30), rec.output()
        at_match = len(pub.sent)
        assert w.wait_for(lambda: len(pub.sent) > at_match + 600, 30)  # 3 s of recording
        os.kill(rec.pid, signal.SIGKILL)
        killed_at = time.monotonic()
        rec.wait(10)
        sent = list(pub.sent)
    finally:
        w.close()
        if rec.alive():
            rec.stop()
    bag, seqs = _seqs(str(tmp_path / 'killed'))
    assert bag.truncated, 'a killed recorder cannot have finished its file'
    assert seqs and seqs == list(range(seqs[0], seqs[0] + len(seqs))), 'gaps or reordering'
    old_enough = [s for t, s in sent if t < killed_at - 1.0 and s >= seqs[0]]
    missing = sorted(set(old_enough) - set(seqs))
    assert not missing, f'{len(missing)} messages older than 1 s lost: {missing[:10]}'


def test_sigint_finishes_the_bag_and_new_topics_are_discovered(tmp_path):
    w = Watcher('rec_watcher')
    rec = _recorder(tmp_path, 'clean', '-p', 'topics:=/winch/command /late/topic /diagnostics')
    try:
        w.subscribe(DiagnosticArray, '/diagnostics')
        pub = Publisher(w, '/winch/command', 100.0)
        assert w.wait_for(lambda: w.node.count_subscribers('/winch/command') > 0, 30), rec.output()
        late = Publisher(w, '/late/topic', 20.0)  # appears after the recorder started
        assert w.wait_for(lambda: w.node.count_subscribers('/late/topic') > 0, 30), rec.output()
        other = Publisher(w, '/not/wanted', 20.0)
        diag = w.wait_for_message('/diagnostics', 15, lambda m: any(
            s.name.endswith('recorder') and any(kv.key == 'messages' and int(kv.value) > 50 for kv in s.values)
            for s in m.status))
        assert diag is not None, rec.output()
        values = {kv.key: kv.value for s in diag.status if s.name.endswith('recorder') for kv in s.values}
        assert values['bag'].endswith('clean') and values['file'] == 'clean_0.mcap' and float(values['size_mb']) > 0
        assert wait_for(lambda: len(late.sent) > 20, 20)
        rec.signal(signal.SIGINT)
        assert rec.wait(20) == 0, rec.output()
        n_cmd, n_other = len(pub.sent), len(other.sent)
    finally:
        w.close()
        if rec.alive():
            rec.stop()
    assert n_other > 0
    with AnyReader([tmp_path / 'clean']) as r:  # finished: summary, metadata.yaml
        topics = {c.topic for c in r.connections}
        counts = {c.topic: c.msgcount for c in r.connections}
    assert topics == {'/winch/command', '/late/topic', '/diagnostics'}
    assert 0 < counts['/winch/command'] <= n_cmd and counts['/late/topic'] > 10
    bag, seqs = _seqs(str(tmp_path / 'clean'))
    assert not bag.truncated and seqs == list(range(seqs[0], seqs[0] + len(seqs)))


def test_unwritable_output_is_reported_and_the_node_stays_up(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('not a folder')
    w = Watcher('bad_rec_watcher')
    rec = start_node('kite_control', 'recorder', '-p', f'output_dir:={blocker}')
    try:
        w.subscribe(DiagnosticArray, '/diagnostics')
        diag = w.wait_for_message('/diagnostics', 20, lambda m: any(
            s.name.endswith('recorder') and _level(s) == 2 for s in m.status))
        assert diag is not None, rec.output()
        assert 'cannot create' in [s for s in diag.status if s.name.endswith('recorder')][0].message
        assert rec.alive()
    finally:
        rec.stop()
        w.close()


def _recorder_values(w, pred, timeout_s=20):
    diag = w.wait_for_message('/diagnostics', timeout_s, lambda m: any(
        s.name.endswith('recorder') and pred({kv.key: kv.value for kv in s.values}) for s in m.status))
    return None if diag is None else {kv.key: kv.value for s in diag.status if s.name.endswith('recorder')
                                      for kv in s.values}


def test_record_service_stops_and_starts_bags(tmp_path):
    from std_srvs.srv import SetBool
    w = Watcher('record_srv_watcher')
    rec = _recorder(tmp_path, 'first', '-p', 'topics:=/winch/command', '-p', 'record_on_start:=false')
    try:
        w.subscribe(DiagnosticArray, '/diagnostics')
        pub = Publisher(w, '/winch/command', 100.0)
        assert w.wait_for(lambda: w.node.count_subscribers('/winch/command') > 0, 30), rec.output()
        # not recording yet: said on /diagnostics, nothing written
        assert _recorder_values(w, lambda v: v.get('recording') == 'false') is not None, rec.output()
        assert not (tmp_path / 'first').exists()
        # counted before the request: what is sent while its answer travels back is recorded too
        started = len(pub.sent)
        r = w.call(SetBool, '/recorder/record', SetBool.Request(data=True), 20)
        assert r.success and 'recording into' in r.message and r.message.endswith('first'), r.message
        v = _recorder_values(w, lambda v: v.get('recording') == 'true' and int(v.get('messages', 0)) > 50)
        assert v is not None and v['bag'].endswith('first'), rec.output()
        again = w.call(SetBool, '/recorder/record', SetBool.Request(data=True), 20)
        assert again.success and 'already recording' in again.message
        r = w.call(SetBool, '/recorder/record', SetBool.Request(data=False), 20)
        stopped = len(pub.sent)
        assert r.success and 'bag finished' in r.message, r.message
        assert _recorder_values(w, lambda v: v.get('recording') == 'false'
                                and v.get('last_finished', '').endswith('first')) is not None
        # the first bag is finished (summary, metadata.yaml) while the node runs on
        with AnyReader([tmp_path / 'first']) as reader:
            n_first = reader.message_count
        assert 0 < n_first <= stopped - started + 5  # no more than was sent while recording (+ queued ones)
        assert w.wait_for(lambda: len(pub.sent) > stopped + 100, 20)  # sent while stopped: not recorded
        r = w.call(SetBool, '/recorder/record', SetBool.Request(data=True), 20)
        assert r.success and r.message.endswith('first_2'), r.message
        assert _recorder_values(w, lambda v: v.get('bag', '').endswith('first_2')
                                and int(v.get('messages', 0)) > 20) is not None
        rec.signal(signal.SIGINT)
        assert rec.wait(20) == 0, rec.output()
    finally:
        w.close()
        if rec.alive():     # a recorder left on the graph would be every later test's subscriber and health row
            rec.stop()
    _bag1, s1 = _seqs(str(tmp_path / 'first'))
    _bag2, s2 = _seqs(str(tmp_path / 'first_2'))
    assert s1 == list(range(s1[0], s1[0] + len(s1))) and s2 == list(range(s2[0], s2[0] + len(s2)))
    assert s2[0] - s1[-1] > 100  # the pause is a gap between the two bags
    assert len(s1) == n_first


def test_two_recorders_started_together_never_share_a_file(tmp_path):
    """Same output folder and bag name, started at once: each gets its own bag (O_EXCL files)."""
    w = Watcher('twin_watcher')
    twins = [start_node('kite_control', 'recorder', '-r', f'__node:=twin_{k}', '-p', f'output_dir:={tmp_path}',
                        '-p', 'bag_name:=same', '-p', 'topics:=/winch/command', '-p', 'nice:=0') for k in range(2)]
    try:
        pub = Publisher(w, '/winch/command', 100.0)
        assert w.wait_for(lambda: w.node.count_subscribers('/winch/command') >= 2, 60), twins[0].output()
        n = len(pub.sent)
        assert w.wait_for(lambda: len(pub.sent) > n + 200, 30)
        for t in twins:
            t.signal(signal.SIGINT)
        assert [t.wait(20) for t in twins] == [0, 0], [t.output()[-2000:] for t in twins]
    finally:
        w.close()
        for t in twins:
            t.stop()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['same', 'same_2']
    for name in ('same', 'same_2'):
        bag, seqs = _seqs(str(tmp_path / name))
        assert not bag.truncated and len(seqs) > 100 and seqs == list(range(seqs[0], seqs[0] + len(seqs)))
