"""Replay timing: recorded order, spacing divided by the rate (0: no waiting), loop, /clock; and a
real `kite replay --rate 10` process delivering a bag over DDS in order with scaled timing."""
import os
import subprocess
import sys

import pytest
from bagtools import Msgs, write_bag

from kite_control.bag.replay import Player
from kite_control.bag.storage import BagMessage

CMD = 'kite_interfaces/msg/WinchCommand'


class FakeTime:
    def __init__(self):
        self.t = 100.0

    def now(self):
        return self.t

    def sleep(self, s):
        assert s >= 0
        self.t += s


def _msgs(times_s):
    return [BagMessage('/a' if i % 2 else '/b', CMD, bytes([i]), int(t * 1e9), int(t * 1e9)) for i, t in
            enumerate(times_s)]


@pytest.mark.parametrize('rate', [0.5, 1.0, 10.0])
def test_spacing_is_scaled_by_the_rate(rate):
    clock, sent = FakeTime(), []
    times = [5.0, 5.01, 5.5, 7.25, 7.25, 9.0]
    player = Player(lambda m: sent.append((clock.t, m.data)), rate, now=clock.now, sleep=clock.sleep)
    stats = player.play(lambda: iter(_msgs(times)))
    assert [d for _t, d in sent] == [bytes([i]) for i in range(6)]
    for (t, _d), bag_t in zip(sent, times, strict=True):
        assert abs((t - 100.0) - (bag_t - 5.0) / rate) < 1e-9
    assert stats.messages == 6 and abs(stats.bag_span_s - 4.0) < 1e-9


def test_rate_zero_never_waits_and_loop_repeats():
    clock, sent = FakeTime(), []
    player = Player(lambda m: sent.append(m.data), 0.0, now=clock.now, sleep=clock.sleep,
                    keep_going=lambda: len(sent) < 9)
    stats = player.play(lambda: iter(_msgs([0.0, 1.0, 2.0])), loop=True)
    assert clock.t == 100.0 and sent == [bytes([0]), bytes([1]), bytes([2])] * 3 and stats.loops >= 2


def test_start_offset_skips_the_head_and_times_the_rest_from_its_first_message():
    clock, sent = FakeTime(), []
    player = Player(lambda m: sent.append((clock.t, m.data)), 1.0, now=clock.now, sleep=clock.sleep,
                    start_offset_s=0.5)
    stats = player.play(lambda: iter(_msgs([5.0, 5.2, 5.5, 6.0])))
    assert sent == [(100.0, bytes([2])), (100.5, bytes([3]))] and stats.messages == 2
    with pytest.raises(ValueError, match='start offset -1'):
        Player(lambda m: None, start_offset_s=-1)


def test_clock_advances_between_messages_and_never_goes_back():
    clock, ticks = FakeTime(), []
    player = Player(lambda m: None, 2.0, clock=ticks.append, clock_period_s=0.01, now=clock.now, sleep=clock.sleep)
    player.play(lambda: iter(_msgs([1.0, 2.0])))
    assert ticks[0] == 1_000_000_000 and ticks[-1] == 2_000_000_000
    assert all(b >= a for a, b in zip(ticks, ticks[1:], strict=False)) and len(ticks) > 40


def test_negative_rate_is_refused():
    with pytest.raises(ValueError, match='rate'):
        Player(lambda m: None, -1.0)


@pytest.mark.integration
def test_kite_replay_at_rate_10_over_dds(tmp_path):
    from kite_interfaces.msg import WinchCommand

    from helpers.ros import Watcher
    msgs = Msgs(CMD)
    # 4 s of commands at 50 Hz with a 1 s gap in the middle: at R = 10 that is 0.4 s
    times = [k * 0.02 for k in range(100)] + [3.0 + k * 0.02 for k in range(50)]
    items = [('/winch/command', CMD, msgs.make(CMD, sequence=k), 1_000_000_000 + int(t * 1e9))
             for k, t in enumerate(times)]
    write_bag(str(tmp_path / 'b'), msgs, items)
    w = Watcher('replay_watcher')
    try:
        w.subscribe(WinchCommand, '/winch/command', qos=200)
        kite = os.path.join(os.path.dirname(sys.executable), 'kite')
        cmd = [kite if os.path.exists(kite) else 'kite', 'replay', str(tmp_path / 'b'), '--rate', '10',
               '--wait-for-subscribers', '20']
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, proc.stderr
        assert w.wait_for(lambda: w.count('/winch/command') == 150, 10), w.count('/winch/command')
        seqs = [m.sequence for m in w.messages['/winch/command']]
        assert seqs == list(range(150))
        arr = w.arrivals['/winch/command']
        span = arr[-1] - arr[0]
        gap = arr[100] - arr[99]
        # recorded span 3.98 s and gap 1.02 s, divided by 10; generous bounds for a loaded machine
        assert 0.3 < span < 1.5, span
        assert 0.07 < gap < 0.6, gap
    finally:
        w.close()
