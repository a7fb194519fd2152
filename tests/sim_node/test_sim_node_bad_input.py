"""The real `sim` executable given a scenario it cannot load: a clear error, and it keeps running."""
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from mavlink_peer import free_udp_port
from std_srvs.srv import Trigger

from helpers.procs import start_node
from helpers.ros import Watcher

pytestmark = pytest.mark.integration
START_S = 40.0  # generous: the machine is shared


def test_a_bad_scenario_is_reported_and_the_node_keeps_running():
    port = free_udp_port()
    proc = start_node('kite_sim', 'sim', '-p', 'scenario:=no-such-scenario',
                      '-p', f'mavlink_url:=udpout:127.0.0.1:{port}')
    watcher = Watcher('sim_node_bad_scenario')
    watcher.subscribe(DiagnosticArray, '/diagnostics')
    try:
        msg = watcher.wait_for_message('/diagnostics', START_S, where=lambda m: any(
            s.name.endswith('sim') and s.level == DiagnosticStatus.ERROR for s in m.status))
        assert msg is not None, proc.output()
        status = next(s for s in msg.status if s.name.endswith('sim'))
        assert 'no-such-scenario' in status.message
        res = watcher.call(Trigger, '/sim/reset', Trigger.Request(), 10.0)
        assert not res.success and 'no-such-scenario' in res.message
        assert proc.alive()
    finally:
        watcher.close()
        assert proc.stop(10.0) == 0, proc.output()
