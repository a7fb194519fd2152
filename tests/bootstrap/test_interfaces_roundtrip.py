"""Every message and service type of kite_interfaces crosses DDS between two OS processes intact."""
import os
import sys

import pytest
from rclpy.serialization import serialize_message

from helpers.procs import Proc, wait_for
from helpers.ros import Watcher

sys.path.insert(0, os.path.dirname(__file__))
from interface_fill import interface_names, load, seeded  # noqa: E402

pytestmark = pytest.mark.integration
# Names of our own, so another run that shares the DDS domain cannot answer for our peer.
PREFIX = f'/roundtrip_{os.getpid()}'


@pytest.fixture(scope='module')
def peer():
    proc = Proc([sys.executable, os.path.join(os.path.dirname(__file__), 'roundtrip_peer.py'), PREFIX], name='rt_peer')
    watcher = Watcher('roundtrip_test')
    yield proc, watcher
    watcher.close()
    assert proc.stop() == 0, proc.output()


def test_interface_set_is_complete():
    msgs, srvs = interface_names()
    for needed in ('WinchSensors', 'WinchCommand', 'WinchState', 'ControllerStatus', 'GliderState', 'SimTruth'):
        assert needed in msgs
    assert {'SetMode', 'EStop', 'ReleaseCable'} <= set(srvs)


@pytest.mark.parametrize('name', interface_names()[0])
def test_message_roundtrip(peer, name):
    proc, w = peer
    cls = load('kite_interfaces', 'msg', name)
    w.subscribe(cls, f'{PREFIX}/{name}/out')
    pub = w.node.create_publisher(cls, f'{PREFIX}/{name}/in', 10)
    assert wait_for(lambda: pub.get_subscription_count() > 0, 30), f'peer did not subscribe\n{proc.output()}'
    assert wait_for(lambda: w.node.count_publishers(f'{PREFIX}/{name}/out') > 0, 30)
    # Wait until our subscription matched the peer's publisher, so nothing is lost to discovery.
    assert wait_for(lambda: len(w.node.get_publishers_info_by_topic(f'{PREFIX}/{name}/out')) > 0, 30)
    sent = [seeded(cls, f'{name}-{i}'.encode()) for i in range(3)]
    assert all(serialize_message(m) != serialize_message(cls()) for m in sent), 'filler left defaults'
    for _attempt in range(50):  # resend until the peer's echo reaches us (discovery may still settle)
        for m in sent:
            pub.publish(m)
        if w.wait_for(lambda: all(any(r == m for r in w.messages[f'{PREFIX}/{name}/out']) for m in sent), 0.5):
            break
    received = w.messages[f'{PREFIX}/{name}/out']
    for m in sent:
        assert m in received, f'{name}: sent message did not come back field for field'
    w.node.destroy_publisher(pub)


@pytest.mark.parametrize('name', interface_names()[1])
def test_service_roundtrip(peer, name):
    _, w = peer
    cls = load('kite_interfaces', 'srv', name)
    request = seeded(cls.Request, name.encode())
    response = w.call(cls, f'{PREFIX}/{name}', request, timeout_s=30)
    assert response == seeded(cls.Response, repr(request).encode())
