"""The writer's bags are rosbag2 MCAP: rosbags opens them and decodes every message with the bag's
own definitions; the mcap library verifies summary and CRCs; rotation and crash-loss bounds hold."""
import os
import shutil
from pathlib import Path

import yaml
from bagtools import Msgs, write_bag
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from kite_control.bag.mcap_reader import open_bag
from kite_control.bag.mcap_writer import BagWriter, McapFile, qos_profile_dict, qos_yaml
from kite_control.bag.msgdefs import SEPARATOR, field_types, full_definition
from kite_control.bag.storage import TopicInfo

CMD = 'kite_interfaces/msg/WinchCommand'
STATUS = 'kite_interfaces/msg/ControllerStatus'
DIAG = 'diagnostic_msgs/msg/DiagnosticArray'


def _items(msgs, n=400):
    t0 = 1_700_000_000_000_000_000
    for k in range(n):
        yield '/winch/command', CMD, msgs.make(CMD, sequence=k, main_voltage_v=k * 0.05), t0 + k * 20_000_000
        if k % 10 == 0:
            cyc = msgs.make('kite_interfaces/msg/CycleStats', index=k // 10, mech_energy_j=float(k))
            yield '/controller/status', STATUS, msgs.make(STATUS, mode=4, mode_name='AUTO', cycles=[cyc],
                                                          last_cycle=cyc), t0 + k * 20_000_000 + 1
        if k % 50 == 0:
            st = msgs.make('diagnostic_msgs/msg/DiagnosticStatus', name='n', message=f'm{k}',
                           values=[msgs.make('diagnostic_msgs/msg/KeyValue', key='k', value=str(k))])
            yield '/diagnostics', DIAG, msgs.make(DIAG, status=[st]), t0 + k * 20_000_000 + 2


def test_full_definition_lists_every_dependency_once():
    text = full_definition(STATUS)
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    # named as the fields spell them (rosbag2; Foxglove resolves a field type by exactly that name)
    assert headers == ['MSG: kite_interfaces/CycleStats', 'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert text.count(SEPARATOR) == 3
    assert field_types('uint8 A = 1\nuint8 B=2\nstd_msgs/Header h\nfoo/Bar[] x\nBaz[<=3] y\nstring<=5 s\n'
                       '# Qux q\nint32[4] z\n', 'pkg') == ['foo/Bar', 'pkg/Baz', 'std_msgs/Header']


def test_full_definition_is_rosbag2s_text_byte_for_byte():
    """rosbag2_cpp LocalMessageDefinitionSource: the file as it is, then per dependency (sorted, depth
    first, each once) a newline, 80 '=', 'MSG: <name as the field wrote it>' and that file."""
    files = {('pkg', 'Top'): '# top\nstd_msgs/Header header\nInner[] inners\nfoo/Bar[<=3] bars\nstring<=5 s\n'
                             'uint8 A = 1\n',
             ('std_msgs', 'Header'): 'builtin_interfaces/Time stamp\nstring frame_id\n',
             ('pkg', 'Inner'): 'builtin_interfaces/Time t\nfloat64 x\n',
             ('foo', 'Bar'): 'int32 y\n',
             ('builtin_interfaces', 'Time'): 'int32 sec\nuint32 nanosec\n'}
    text = full_definition('pkg/msg/Top', lambda package, name: files[(package, name)])

    def dep(name, body):
        return f'\n{SEPARATOR}\nMSG: {name}\n{body}'
    assert text == (files[('pkg', 'Top')] + dep('foo/Bar', files[('foo', 'Bar')])
                    + dep('pkg/Inner', files[('pkg', 'Inner')])
                    + dep('builtin_interfaces/Time', files[('builtin_interfaces', 'Time')])
                    + dep('std_msgs/Header', files[('std_msgs', 'Header')]))


def test_rosbags_reads_every_message_with_the_bags_own_definitions(tmp_path):
    msgs = Msgs(CMD, STATUS, DIAG)
    items = list(_items(msgs))
    write_bag(str(tmp_path / 'b'), msgs, items)
    for path in (tmp_path / 'b', tmp_path / 'b' / 'b_0.mcap'):
        with AnyReader([Path(path)]) as reader:
            store = get_typestore(Stores.EMPTY)  # nothing but what the bag says
            for c in reader.connections:
                assert c.msgdef.data and c.ext.serialization_format == 'cdr'
                store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
                assert c.ext.offered_qos_profiles[0].reliability.name == 'RELIABLE'  # parsed from our YAML
            got = [(c.topic, store.deserialize_cdr(raw, c.msgtype)) for c, _t, raw in reader.messages()]
        assert len(got) == len(items)
        seqs = [m.sequence for topic, m in got if topic == '/winch/command']
        assert seqs == list(range(400))
        status = [m for topic, m in got if topic == '/controller/status']
        assert status[3].cycles[0].index == 3 and status[3].mode_name == 'AUTO'
        diags = [m for topic, m in got if topic == '/diagnostics']
        assert diags[-1].status[0].values[0].value == '350'


def test_mcap_summary_crcs_profile_and_rosbag2_metadata(tmp_path):
    msgs = Msgs(CMD, STATUS, DIAG)
    write_bag(str(tmp_path / 'b'), msgs, _items(msgs))
    path = tmp_path / 'b' / 'b_0.mcap'
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == 400 + 40 + 8
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
        assert all('offered_qos_profiles' in c.metadata for c in summary.channels.values())
        assert len(list(reader.iter_messages())) == 448
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    info = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
    assert info['storage_identifier'] == 'mcap' and info['message_count'] == 448
    with open(path, 'rb') as f:  # every chunk CRC and the data-section CRC, record by record
        assert sum(1 for _ in StreamReader(f, validate_crcs=True).records) > 448
    folder_info = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count'] for t in folder_info['topics_with_message_count']}
    assert counts == {'/winch/command': 400, '/controller/status': 40, '/diagnostics': 8}


def test_rotation_by_size_and_by_time(tmp_path):
    msgs = Msgs(CMD, STATUS, DIAG)
    w = write_bag(str(tmp_path / 'size'), msgs, _items(msgs, 3000), max_bag_size_mb=0.03)
    files = sorted(os.listdir(tmp_path / 'size'))
    assert len(w.finished_files) >= 2 and 'metadata.yaml' in files
    bag = open_bag(str(tmp_path / 'size'))
    seqs = [msgs.decode(m.data, CMD).sequence for m in bag.messages(['/winch/command'])]
    assert seqs == list(range(3000))  # nothing lost or reordered across files
    now = [0.0]
    w = BagWriter(str(tmp_path / 'time'), max_bag_duration_s=1.0, clock=lambda: now[0])
    w.create_topic(TopicInfo('/winch/command', CMD, 'cdr', ''))
    for k in range(50):
        now[0] = k * 0.1
        w.write('/winch/command', msgs.cdr(msgs.make(CMD, sequence=k), CMD), k)
    w.close()
    assert len(w.finished_files) == 4  # 0-1, 1-2, 2-3, 3-4 s finished; 4-4.9 s in the last file
    assert [f for f in sorted(os.listdir(tmp_path / 'time')) if f.endswith('.mcap')] == \
        [f'time_{i}.mcap' for i in range(5)]
    with AnyReader([tmp_path / 'time']) as r:
        assert r.message_count == 50


def test_unclosed_file_keeps_everything_older_than_the_flush_period(tmp_path):
    msgs = Msgs(CMD)
    now = [0.0]
    f = McapFile(str(tmp_path / 'live.mcap'), flush_period_s=0.5, clock=lambda: now[0])
    f.create_topic(TopicInfo('/winch/command', CMD, 'cdr', qos_yaml([qos_profile_dict()])))
    for k in range(1000):  # 10 s at 100 Hz
        now[0] = k * 0.01
        f.write('/winch/command', msgs.cdr(msgs.make(CMD, sequence=k), CMD), k * 10_000_000)
    # the process dies here: copy what is on disk, as a SIGKILL would leave it
    shutil.copy(tmp_path / 'live.mcap', tmp_path / 'killed.mcap')
    bag = open_bag(str(tmp_path / 'killed.mcap'))
    seqs = [msgs.decode(m.data, CMD).sequence for m in bag.messages()]
    assert bag.truncated
    assert seqs == list(range(len(seqs)))
    assert seqs[-1] >= 999 - 50  # at most the last 0.5 s missing
