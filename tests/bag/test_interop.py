"""Acceptance: a fresh `kite up --record` bag decodes completely, every message, with the libraries
the Foxglove app uses (@mcap/core, @foxglove/rosmsg 5.0.5 `parse(text, {ros2: true})`,
@foxglove/rosmsg2-serialization; npm packages pinned in interop/package-lock.json, installed by
`npm ci` on first use), with rosbags, and with mcap-ros2-support's decoder -- and the three agree
on every value. Foxglove's parser refused the bags whose schemas named a dependency
'MSG: std_msgs/msg/Header' for a `std_msgs/Header` field; the schemas now are rosbag2's own."""
import json

import pytest
from interop_tools import differences, ensure_npm_packages, foxglove, mcap_ros2_decode, rosbags_decode
from mcap.reader import make_reader

from kite_control.bag.msgdefs import full_definition

from helpers.procs import free_udp_port, kite_cli

pytestmark = pytest.mark.integration


@pytest.fixture(scope='module')
def fresh_bag(tmp_path_factory):
    import subprocess
    ensure_npm_packages()
    out = tmp_path_factory.mktemp('interop')
    port = free_udp_port()
    cmd = [kite_cli(), 'up', '--profile', 'sim', '--mode', 'auto', '--duration', '12', '--record', str(out),
           '--headless', '--console-port', '0', '--startup-timeout', '90',
           '--set', f'sim.mavlink_url=udpout:127.0.0.1:{port}',
           '--set', f'mavlink_bridge.fcu_url=udpin:127.0.0.1:{port}']
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    (bag,) = [p for p in out.iterdir() if p.is_dir()]
    files = sorted(str(p) for p in bag.glob('*.mcap'))
    assert files, list(bag.iterdir())
    return str(bag), files


@pytest.fixture(scope='module')
def decoded(fresh_bag):
    bag, files = fresh_bag
    fox, report = foxglove(files)
    ours = {}
    for path in files:
        for topic, items in mcap_ros2_decode(path).items():
            ours.setdefault(topic, []).extend(items)
    return {'foxglove': fox, 'report': report, 'rosbags': rosbags_decode(bag), 'mcap_ros2': ours}


def _summary_counts(files):
    counts = {}
    for path in files:
        with open(path, 'rb') as f:
            s = make_reader(f).get_summary()
        for cid, n in s.statistics.channel_message_counts.items():
            topic = s.channels[cid].topic
            counts[topic] = counts.get(topic, 0) + n
    return counts


def test_foxglove_libraries_decode_every_message(fresh_bag, decoded):
    _bag, files = fresh_bag
    report = decoded['report']
    assert report['errors'] == [], report['errors'][:10]
    expected = _summary_counts(files)
    got = {t: len(v) for t, v in decoded['foxglove'].items()}
    assert got == {t: n for t, n in expected.items() if n}, (got, expected)
    for path, f in report['files'].items():
        assert f['streamed'] == sum(t['count'] for t in f['topics'].values()), (path, f)
        assert f['maxTrailingBytes'] <= 3, (path, f)  # at most CDR's alignment padding left unread
    # the graph's own types and ROS's are all there, each decoded
    types = {t['type'] for f in report['files'].values() for t in f['topics'].values()}
    for t in ('kite_interfaces/msg/WinchState', 'kite_interfaces/msg/ControllerStatus',
              'kite_interfaces/msg/GliderState', 'diagnostic_msgs/msg/DiagnosticArray', 'sensor_msgs/msg/Imu'):
        assert t in types, sorted(types)
    trailing = max(f['maxTrailingBytes'] for f in report['files'].values())
    print(f"foxglove: {sum(got.values())} messages on {len(got)} topics decoded, {trailing} bytes at most left "
          f"unread: {json.dumps(got)}")


def test_rosbags_and_mcap_ros2_support_decode_every_message_and_all_three_agree(fresh_bag, decoded):
    _bag, files = fresh_bag
    expected = {t: n for t, n in _summary_counts(files).items() if n}
    for name in ('rosbags', 'mcap_ros2'):
        got = {t: len(v) for t, v in decoded[name].items()}
        assert got == expected, (name, got, expected)
    assert differences(decoded['foxglove'], decoded['rosbags']) == []
    assert differences(decoded['foxglove'], decoded['mcap_ros2']) == []
    # the values are the recorded ones, not defaults: the winch moved and the glider flew
    lengths = [m['cable_length_m'] for _t, m in decoded['foxglove']['/winch/state']]
    assert max(lengths) - min(lengths) > 0.1, (min(lengths), max(lengths))


def test_schemas_are_rosbag2s_text(fresh_bag):
    """Each schema is the text rosbag2's LocalMessageDefinitionSource makes for its type."""
    _bag, files = fresh_bag
    with open(files[0], 'rb') as f:
        schemas = make_reader(f).get_summary().schemas.values()
    for s in schemas:
        assert s.encoding == 'ros2msg'
        assert s.data.decode() == full_definition(s.name), s.name
        assert 'MSG: std_msgs/msg/' not in s.data.decode(), s.name
