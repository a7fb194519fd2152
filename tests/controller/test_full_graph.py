"""The full graph as separate processes (sim, driver, estimator, controller) over DDS: AUTO at 22 m/s
generates net positive electrical energy over at least 5 cycles. Long (a few minutes of real time):
marked soak, run by `make soak`."""
import pytest

from helpers.procs import start_node
from helpers.ros import Watcher

pytestmark = [pytest.mark.integration, pytest.mark.soak, pytest.mark.timeout(900)]
GEAR = '2.0'   # thesis-6.4c: gear 2, deploy 25 A, retrieve 3 A, retrieve pitch -3 deg


def test_auto_generates_over_five_cycles_at_22_mps():
    from kite_interfaces.msg import ControllerStatus
    procs = [
        start_node('kite_sim', 'sim', '-p', 'scenario:=thesis-6.4c', '-p', 'start_airborne:=true',
                   '-p', 'mavlink_url:=udpout:127.0.0.1:14999'),
        start_node('kite_winch_driver', 'winch_driver'),
        start_node('kite_control', 'estimator', '-p', 'estimator:=lag', '-p', f'gear_ratio:={GEAR}'),
        # a short relay (95..115 m) so five cycles fit in a few minutes; set-points as thesis-6.4c
        start_node('kite_control', 'controller', '-p', 'start_mode:=auto', '-p', f'gear_ratio:={GEAR}',
                   '-p', 'require_autopilot:=false', '-p', 'cable_min_m:=95.0', '-p', 'cable_max_m:=115.0',
                   '-p', 'deploy_current_a:=25.0', '-p', 'retrieve_current_a:=3.0',
                   '-p', 'pitch_retrieve_rad:=-0.0524', '-p', 'storage_current_a:=0.0',
                   '-p', 'estimate_timeout_s:=1.5'),   # no drum in thesis-6.4c; a loaded test machine
    ]
    w = Watcher('full_graph_test')
    try:
        w.subscribe(ControllerStatus, '/controller/status', keep=50)
        st = w.wait_for_message('/controller/status', 600.0, where=lambda m: m.cycle_count >= 6)
        logs = '\n'.join(p.name + ':\n' + p.output()[-3000:] for p in procs)
        assert st is not None, (w.last('/controller/status'), logs)
        cycles = [c for c in st.cycles if c.index >= 2]          # the first cycle starts off the relay
        assert len(cycles) >= 5
        energy = sum(c.elec_energy_generated_j for c in cycles)
        assert energy > 0.0, [(c.index, c.elec_energy_generated_j) for c in cycles]
        assert st.mode == ControllerStatus.MODE_AUTO, st.last_transition_reason
    finally:
        w.close()
        for p in reversed(procs):
            p.stop()
