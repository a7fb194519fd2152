"""What survives a crash or power cut, without a process: bag files created exclusively (never
another's truncated), fsync of each file and folder, metadata.yaml replaced atomically, recover
refusing files outside the bag folder and replacing a file atomically, the events that fsync at
once. (The power cut itself, with a real recorder: test_power_cut.py.)"""
import os
import stat

import pytest
import yaml
from bagtools import Msgs, write_bag

from kite_control.bag import durable
from kite_control.bag.durable import BagExists, atomic_write_text, inside
from kite_control.bag.mcap_reader import open_bag
from kite_control.bag.mcap_writer import BagWriter, McapFile
from kite_control.bag.recover import main as recover_main
from kite_control.bag.recover import recover
from kite_control.bag.storage import BagError, TopicInfo
from kite_control.bag.sync_triggers import SyncTriggers

CMD = 'kite_interfaces/msg/WinchCommand'


@pytest.fixture(scope='module')
def msgs():
    return Msgs(CMD)


def _items(msgs, n=2000):
    return [('/winch/command', CMD, msgs.make(CMD, sequence=k), 1_000_000_000 + k * 10_000_000) for k in range(n)]


@pytest.fixture
def fsyncs(monkeypatch):
    """The kinds ('file'/'folder') and paths of everything fsynced."""
    seen = []
    real = os.fsync

    def spy(fd):
        real(fd)
        kind = 'folder' if stat.S_ISDIR(os.fstat(fd).st_mode) else 'file'
        seen.append((kind, os.readlink(f'/proc/self/fd/{fd}')))
    monkeypatch.setattr(os, 'fsync', spy)
    return seen


def test_a_bag_file_is_never_overwritten(tmp_path, msgs):
    victim = tmp_path / 'taken.mcap'
    victim.write_bytes(b'another recorder was here')
    with pytest.raises(BagExists) as err:
        McapFile(str(victim))
    assert 'exists already' in str(err.value) and victim.read_bytes() == b'another recorder was here'
    write_bag(str(tmp_path / 'b'), msgs, _items(msgs, 10))
    with pytest.raises(BagExists):  # a second recorder on the first one's folder
        BagWriter(str(tmp_path / 'b'))
    (tmp_path / 'empty').mkdir()
    first = BagWriter(str(tmp_path / 'empty'))  # two recorders that both saw the folder empty:
    with pytest.raises(BagExists):                # the second one's O_EXCL create fails
        McapFile(first.current.path)
    first.close()


def test_files_and_folders_are_fsynced_and_metadata_replaced_atomically(tmp_path, msgs, fsyncs):
    folder = tmp_path / 'b'
    w = BagWriter(str(folder), fsync_period_s=0)
    w.create_topic(TopicInfo('/winch/command', CMD, 'cdr', ''))
    assert ('folder', str(tmp_path)) in fsyncs and ('folder', str(folder)) in fsyncs  # both names durable
    w.write('/winch/command', msgs.cdr(msgs.make(CMD, sequence=1), CMD), 1)
    n = len(fsyncs)
    w.sync()
    assert fsyncs[n:] == [('file', w.current.path)]
    w.close()
    assert ('file', w.current.path if w.current else str(folder / 'b_0.mcap')) in fsyncs
    tail = fsyncs[-2:]  # metadata.yaml: its temporary file, then the folder after the rename
    assert tail[0][0] == 'file' and tail[0][1].startswith(str(folder / 'metadata.yaml.')) and \
        tail[1] == ('folder', str(folder))
    assert sorted(os.listdir(folder)) == ['b_0.mcap', 'metadata.yaml']


def test_a_failed_metadata_write_leaves_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / 'metadata.yaml'
    atomic_write_text(str(path), 'old: 1\n')

    def cut(src, dst):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(os, 'replace', cut)
    with pytest.raises(OSError):
        atomic_write_text(str(path), 'new: 2\n')
    assert path.read_text() == 'old: 1\n' and os.listdir(tmp_path) == ['metadata.yaml']


@pytest.mark.parametrize('entry', ['../victim.mcap', '/ABS/victim.mcap', 'link.mcap'])
def test_recover_refuses_files_outside_the_bag_folder(tmp_path, msgs, entry):
    write_bag(str(tmp_path / 'b'), msgs, _items(msgs))
    data = (tmp_path / 'b' / 'b_0.mcap').read_bytes()
    victim = tmp_path / 'victim.mcap'
    victim.write_bytes(data[: len(data) // 2])  # cut short: recover would rewrite it
    folder = tmp_path / 'evil'
    folder.mkdir()
    (folder / 'evil_0.mcap').write_bytes(data)
    entry = entry.replace('/ABS', str(tmp_path))
    if entry == 'link.mcap':
        os.symlink(victim, folder / 'link.mcap')
    (folder / 'metadata.yaml').write_text(yaml.safe_dump(
        {'rosbag2_bagfile_information': {'relative_file_paths': ['evil_0.mcap', entry]}}))
    before = victim.read_bytes()
    with pytest.raises(BagError) as err:
        recover(str(folder))
    assert 'outside the bag folder' in str(err.value) and entry in str(err.value)
    assert victim.read_bytes() == before and not (tmp_path / 'victim.mcap.truncated').exists()
    assert recover_main([str(folder)]) == 2
    bag = open_bag(str(folder))  # reading skips it, and says so
    assert [f.path for f in bag.files] == [str(folder / 'evil_0.mcap')]
    assert any('outside the bag folder' in p for p in bag.problems)


def test_recover_keeps_the_original_until_the_new_file_is_whole(tmp_path, msgs, monkeypatch):
    write_bag(str(tmp_path / 'b'), msgs, _items(msgs))
    data = (tmp_path / 'b' / 'b_0.mcap').read_bytes()
    folder = tmp_path / 'crashed'
    folder.mkdir()
    cut = data[: int(len(data) * 0.6)]
    (folder / 'crashed_0.mcap').write_bytes(cut)
    real_close = McapFile.close

    def dies(self):
        raise OSError(5, 'Input/output error')
    monkeypatch.setattr(McapFile, 'close', dies)
    with pytest.raises(OSError):
        recover(str(folder))
    assert (folder / 'crashed_0.mcap').read_bytes() == cut and os.listdir(folder) == ['crashed_0.mcap']
    monkeypatch.setattr(McapFile, 'close', real_close)
    assert 'recovered' in recover(str(folder))[0]
    assert (folder / 'crashed_0.mcap.truncated').read_bytes() == cut
    assert not open_bag(str(folder)).truncated
    assert sorted(os.listdir(folder)) == ['crashed_0.mcap', 'crashed_0.mcap.truncated', 'metadata.yaml']


def test_inside():
    assert inside('/a/b', 'x.mcap') and inside('/a/b', 'sub/x.mcap')
    assert not inside('/a/b', '../x.mcap') and not inside('/a/b', '/a/b/x.mcap') and not inside('/a/b', '.')


def test_sync_triggers():
    t = SyncTriggers()
    assert t.controller(0, 0, 0) is None                          # the first status: nothing changed
    assert t.controller(0, 0, 4) is None                          # a current limit is no event
    assert t.controller(4, 1, 0) == 'controller mode STOP -> AUTO'
    assert t.controller(4, 2, 0) == 'controller phase 1 -> 2'
    assert t.controller(4, 2, 128) == 'controller flag LINK_LOST'
    assert t.controller(4, 2, 128) is None                        # still lost: no new event
    assert t.controller(6, 0, 128 | 256) == 'controller mode AUTO -> FAULT'
    assert t.diagnostics([('/winch_driver', 0), ('/estimator', 1)]) is None
    assert t.diagnostics([('/winch_driver', 2)]) == 'ERROR on /diagnostics: /winch_driver'
    assert t.diagnostics([('/winch_driver', 2)]) is None          # an ERROR that stays is one event
    assert t.diagnostics([('/winch_driver', 0), ('/winch_driver', 2)]) is not None


def test_durable_module_names_what_it_refuses(tmp_path):
    with pytest.raises(BagError) as err:
        durable.create_exclusive(str(tmp_path / 'no' / 'such' / 'x.mcap'))
    assert 'cannot create' in str(err.value) and 'x.mcap' in str(err.value)
