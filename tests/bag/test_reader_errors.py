"""Missing, empty, foreign and truncated files get clear errors; a truncated file yields what is
readable, in order; recovery makes it a finished bag that rosbags and mcap read."""
import os
import struct
from pathlib import Path

import pytest
from bagtools import Msgs, write_bag
from mcap.reader import make_reader
from mcap.writer import Writer
from rosbags.highlevel import AnyReader

from kite_control.bag.mcap_reader import open_bag
from kite_control.bag.recover import recover
from kite_control.bag.storage import BagError

CMD = 'kite_interfaces/msg/WinchCommand'


@pytest.fixture(scope='module')
def good(tmp_path_factory):
    msgs = Msgs(CMD)
    folder = tmp_path_factory.mktemp('good') / 'b'
    items = [('/winch/command', CMD, msgs.make(CMD, sequence=k), 1_000_000_000 + k * 10_000_000)
             for k in range(2000)]
    write_bag(str(folder), msgs, items, chunk_size=4096)
    return msgs, folder / 'b_0.mcap'


def test_missing_file(tmp_path):
    with pytest.raises(BagError, match='no such file'):
        open_bag(str(tmp_path / 'nope.mcap'))


def test_empty_file(tmp_path):
    (tmp_path / 'e.mcap').write_bytes(b'')
    with pytest.raises(BagError, match='empty'):
        open_bag(str(tmp_path / 'e.mcap'))


@pytest.mark.parametrize('content', [b'SQLite format 3\x00' + b'\x00' * 100, b'\x89PNG\r\n\x1a\n' + b'x' * 50,
                                     b'hello'])
def test_foreign_file(tmp_path, content):
    (tmp_path / 'f.mcap').write_bytes(content)
    with pytest.raises(BagError, match='not an MCAP file'):
        open_bag(str(tmp_path / 'f.mcap'))


def test_mcap_that_is_not_a_ros2_bag(tmp_path):
    with open(tmp_path / 'j.mcap', 'wb') as f:
        w = Writer(f)
        w.start(profile='', library='test')
        w.finish()
    with pytest.raises(BagError, match="profile is '', not 'ros2'"):
        open_bag(str(tmp_path / 'j.mcap'))


def test_folder_without_bag_files(tmp_path):
    with pytest.raises(BagError, match='no .mcap files'):
        open_bag(str(tmp_path))


def test_truncated_anywhere_yields_an_ordered_prefix(good, tmp_path):
    msgs, path = good
    data = path.read_bytes()
    last = -1
    for cut in range(200, len(data), max(1, len(data) // 23)):
        p = tmp_path / f'cut{cut}.mcap'
        p.write_bytes(data[:cut])
        bag = open_bag(str(p))
        seqs = [msgs.decode(m.data, CMD).sequence for m in bag.messages()]
        assert seqs == list(range(len(seqs))), cut
        assert bag.truncated and 'ends early' in bag.problems[0]
        assert len(seqs) >= last  # a longer piece never yields less
        last = len(seqs)
    assert last > 1500


def test_damaged_chunk_is_reported_and_the_rest_before_it_kept(good, tmp_path):
    msgs, path = good
    data = bytearray(path.read_bytes())
    with open(path, 'rb') as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    victim = chunks[len(chunks) // 2]
    # flip a byte inside the compressed records of the middle chunk
    data[victim.chunk_start_offset + victim.chunk_length - 5] ^= 0xFF
    (tmp_path / 'bad.mcap').write_bytes(bytes(data))
    bag = open_bag(str(tmp_path / 'bad.mcap'))
    seqs = [msgs.decode(m.data, CMD).sequence for m in bag.messages()]
    assert bag.problems and seqs == list(range(len(seqs))) and 0 < len(seqs) < 2000
    # called damaged, with the chunk's own byte offset: not a crash ("ends early") and not a vague place
    assert f'is damaged: the chunk (record) at byte {victim.chunk_start_offset} is corrupt' in bag.problems[0]
    assert 'ends early' not in bag.problems[0]


def test_damaged_chunk_header_is_damage_not_an_early_end(good, tmp_path):
    msgs, path = good
    data = bytearray(path.read_bytes())
    with open(path, 'rb') as f:
        first = make_reader(f).get_summary().chunk_indexes[0]
    for i in range(32):  # 32 bytes flipped inside the first chunk's header fields
        data[first.chunk_start_offset + 40 + i] ^= 0xFF
    (tmp_path / 'bad.mcap').write_bytes(bytes(data))
    bag = open_bag(str(tmp_path / 'bad.mcap'))
    assert list(bag.messages()) == []
    assert 'is damaged' in bag.problems[0] and 'ends early' not in bag.problems[0], bag.problems


def test_header_cut_off_says_why(good, tmp_path):
    _msgs, path = good
    (tmp_path / 'cut.mcap').write_bytes(path.read_bytes()[:40])
    with pytest.raises(BagError) as err:
        open_bag(str(tmp_path / 'cut.mcap'))
    text = str(err.value)
    reason = text.split('MCAP header unreadable:', 1)[1].strip()
    assert 'cut.mcap' in text and 'ends inside a record' in reason and '40 bytes' in reason, text


def test_recovery_makes_a_truncated_bag_readable_by_rosbags(good, tmp_path):
    msgs, path = good
    folder = tmp_path / 'crashed'
    folder.mkdir()
    data = path.read_bytes()
    (folder / 'crashed_0.mcap').write_bytes(data[: int(len(data) * 0.7)])
    readable = sum(1 for _ in open_bag(str(folder)).messages())
    with pytest.raises(Exception):  # noqa: B017 - rosbags refuses a file with no footer
        with AnyReader([folder / 'crashed_0.mcap']) as r:
            list(r.messages())
    lines = recover(str(folder))
    assert 'recovered' in lines[0] and os.path.exists(folder / 'crashed_0.mcap.truncated')
    with AnyReader([Path(folder)]) as r:
        assert r.message_count == readable
        seqs = [r.deserialize(raw, c.msgtype).sequence for c, _t, raw in r.messages()]
    assert seqs == list(range(readable))
    with open(folder / 'crashed_0.mcap', 'rb') as f:
        assert make_reader(f, validate_crcs=True).get_summary().statistics.message_count == readable
    assert struct.unpack('<Q', data[-8 - 29:-8 - 21])  # sanity: the source had a footer
