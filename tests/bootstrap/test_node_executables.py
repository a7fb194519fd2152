"""Each installed node executable comes up on the ROS graph, reports on /diagnostics, and exits 0
within 5 s of SIGINT."""
import os
import signal
import tempfile

import pytest
from ament_index_python.packages import get_package_prefix

from helpers.procs import Proc, wait_for
from helpers.ros import Watcher

pytestmark = pytest.mark.integration
FASTDDS_LEASE_S = 20.0     # rmw_fastrtps_cpp's participant lease duration (Fast DDS default)

# Every node of the design card, by package; `kite` (the CLI) is installed beside them but is no node.
NODES = [('kite_sim', 'sim'), ('kite_winch_driver', 'winch_driver'), ('kite_control', 'estimator'),
         ('kite_control', 'controller'), ('kite_control', 'mavlink_bridge'), ('kite_control', 'console'),
         ('kite_control', 'recorder')]
# Executables that run several of those nodes in one process (composition), by the node names they hold.
COMPOSED = {('kite_control', 'estimator_controller'): ('estimator', 'controller')}


def test_every_installed_executable_is_a_known_node():
    found = set()
    for package in {p for p, _ in NODES}:
        folder = os.path.join(get_package_prefix(package), 'lib', package)
        found |= {(package, f) for f in os.listdir(folder) if f != 'kite'}
    assert found == set(NODES) | set(COMPOSED)


@pytest.fixture(scope='module')
def watcher():
    from diagnostic_msgs.msg import DiagnosticArray
    w = Watcher('exe_test_watcher')
    w.subscribe(DiagnosticArray, '/diagnostics')
    yield w
    w.close()


@pytest.mark.parametrize('package,exe', NODES)
def test_node_starts_and_stops_on_sigint(watcher, package, exe):
    path = os.path.join(get_package_prefix(package), 'lib', package, exe)
    assert os.access(path, os.X_OK), path
    name = f'bt_{exe}_{os.getpid()}'
    with tempfile.TemporaryDirectory() as cwd:  # a recorder writes its bag here, not in the repo
        proc = Proc([path, '--ros-args', '-r', f'__node:={name}'], name=exe, cwd=cwd)
        try:
            assert watcher.wait_for_node(name, 30), f'{exe} not on the graph:\n{proc.output()}'
            assert proc.alive(), proc.output()
            # every node reports on /diagnostics, under its own name, at least once a second
            assert watcher.wait_for_message('/diagnostics', 15, where=lambda m: any(
                st.name.rsplit('/', 1)[-1] == name for st in m.status)), f'{exe}: nothing on /diagnostics'
            proc.signal(signal.SIGINT)
            rc = proc.wait(5.0)
            assert rc == 0, f'{exe} exit {rc} after SIGINT:\n{proc.output()}'
        finally:
            if proc.alive():
                proc.stop(1)
    # Its goodbye (Fast DDS's participant removal, best effort) can be lost on a loaded machine; the watcher then
    # keeps the node until the lease runs out, which a fresh-clone CI run saw take more than 50 s. A participant that
    # joins after the exit cannot learn of a process that is gone: once it has found the watcher, the node must be
    # absent from its graph.
    if not wait_for(lambda: name not in _node_names(watcher), FASTDDS_LEASE_S + 5):
        late = Watcher(f'exe_test_late_{os.getpid()}')
        try:
            assert late.wait_for_node(watcher.node.get_name(), 30), 'a new participant found no peer in 30 s'
            assert not late.wait_for(lambda: name in _node_names(late), 3.0), \
                f'{exe} is on the graph of a participant that joined after it exited'
        finally:
            late.close()


@pytest.mark.parametrize('package,exe', list(COMPOSED))
def test_composed_nodes_start_under_their_own_names_and_stop_on_sigint(watcher, package, exe):
    path = os.path.join(get_package_prefix(package), 'lib', package, exe)
    ns = f'bt_{exe}_{os.getpid()}'
    proc = Proc([path, '--ros-args', '-r', f'__ns:=/{ns}'], name=exe)
    try:
        for node in COMPOSED[(package, exe)]:
            assert watcher.wait_for(lambda n=node: (n, f'/{ns}') in watcher.node.get_node_names_and_namespaces(), 30), \
                f'{exe}: no /{ns}/{node} on the graph:\n{proc.output()}'
        for node in COMPOSED[(package, exe)]:
            assert watcher.wait_for_message('/diagnostics', 15, where=lambda m, n=node: any(
                st.name.rsplit('/', 1)[-1] == n for st in m.status)), \
                f'{exe}: nothing on /diagnostics from {node}'
        proc.signal(signal.SIGINT)
        assert proc.wait(5.0) == 0, proc.output()
    finally:
        if proc.alive():
            proc.stop(1)


def _node_names(w: Watcher):
    return [n for n, _ in w.node.get_node_names_and_namespaces()]
