"""Issue 22 item 6 on the real graph: start-ups of sim (airborne), driver, estimator and controller (AUTO),
as `kite up --mode auto` starts them, each in this run's own ROS domain. No `valid` /winch/state may carry
|mech_power_w| above the estimator's mech_power_bound_w, and the energy counter stays physical.

Three start-ups here (integration); the full 20 are the soak test below (make soak)."""
import socket
import time

import pytest

from kite_common.timeutil import stamp_to_s
from kite_control.estimation.energy import MECH_POWER_BOUND_W

WATCH_S = 4.0      # after the first valid /winch/state: the start-up transient the issue saw lasted 0.3 s
VALID_DEADLINE_S = 60.0   # a loaded machine: the deadline for convergence, not a figure


def _any_valid(w) -> bool:
    with w._lock:
        return any(m.valid for m in w.messages['/winch/state'])


def _said(diags, node: str) -> str:
    """A node's last /diagnostics message and values, '-' if it said nothing."""
    mine = [st for m in diags for st in m.status if st.name.endswith(node)]
    return (f'{mine[-1].message}: ' + ', '.join(f'{kv.key}={kv.value}' for kv in mine[-1].values)) if mine else '-'


def _longest_gap(times) -> float:
    return max((b - a for a, b in zip(times, times[1:], strict=False)), default=float('nan'))


def _why_not_valid(w, procs) -> str:
    """What the estimator and the driver said (last /diagnostics), the last state, who is on the hardware seam,
    then the nodes' logs."""
    with w._lock:
        diags = list(w.messages['/diagnostics'])
        last = w.messages['/winch/state'][-1] if w.messages['/winch/state'] else None
        analog = [stamp_to_s(m.header.stamp) for m in w.messages['/hw/analog']]
        arrived = list(w.arrivals['/hw/analog'])
    gaps = (f'/hw/analog: {len(analog)} readings, the longest gap {_longest_gap(analog):.3f} s between the sim\'s '
            f'stamps, {_longest_gap(arrived):.3f} s between arrivals here')
    state = (f'speed {last.cable_speed_mps:.3f} m/s, tension {last.tension_n:.1f} N, power {last.mech_power_w:.0f} W'
             if last else '-')
    return (f'the estimate never became valid; estimator: {_said(diags, "estimator")}; driver: '
            f'{_said(diags, "winch_driver")}; sim: {_said(diags, "/sim")}; last state: {state}\n'
            f'{gaps}\n{w.endpoints("/hw/encoder", "/hw/analog", "/hw/servo", "/winch/sensors")}\n'
            + '\n'.join(f'--- {p.name} (alive {p.alive()}):\n{p.output()[-1500:]}' for p in procs))


def _one_startup(index: int):
    from diagnostic_msgs.msg import DiagnosticArray

    from kite_common.qos import STREAM
    from kite_interfaces.msg import HwAnalog, WinchState

    from helpers.procs import start_node
    from helpers.ros import Watcher
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(('127.0.0.1', 0))
        mav = s.getsockname()[1]
    w = Watcher(f'startup_watcher_{index}')
    w.subscribe(WinchState, '/winch/state', STREAM, keep=5000)
    w.subscribe(DiagnosticArray, '/diagnostics', keep=200)
    w.subscribe(HwAnalog, '/hw/analog', STREAM, keep=20000)
    procs = []
    try:
        procs.append(start_node('kite_sim', 'sim', '-p', 'start_airborne:=true',
                                '-p', f'mavlink_url:=udpout:127.0.0.1:{mav}'))
        procs.append(start_node('kite_winch_driver', 'winch_driver'))
        procs.append(start_node('kite_control', 'estimator'))
        procs.append(start_node('kite_control', 'controller', '-p', 'start_mode:=auto'))
        procs.append(start_node('kite_control', 'mavlink_bridge', '-p', f'fcu_url:=udpin:127.0.0.1:{mav}'))
        # a loaded 2-core machine starts five rclpy processes slowly: the deadline is for the start, not a figure
        assert w.wait_for(lambda: w.count('/winch/state') > 0, 90), '\n'.join(
            f'--- {p.name} (alive {p.alive()}):\n{p.output()[-1500:]}' for p in procs)
        # the Kalman is valid only once it has converged (convergence.py): a deadline for that, then the watch
        assert w.wait_for(lambda: _any_valid(w), VALID_DEADLINE_S), _why_not_valid(w, procs)
        first = time.monotonic()
        w.wait_for(lambda: time.monotonic() - first > WATCH_S, WATCH_S + 1)
        with w._lock:
            states = list(w.messages['/winch/state'])
        return states
    finally:
        # watcher first: deleting its writers while stopped nodes drop out can deadlock Fast DDS (docs/reliability.md)
        w.close()
        for p in reversed(procs):
            p.stop(8)


def _check(states):
    valid = [m for m in states if m.valid]
    assert valid, 'the estimate never became valid'
    worst = max(abs(m.mech_power_w) for m in valid)
    assert worst <= MECH_POWER_BOUND_W, f'a valid state with {worst:.0f} W'
    span = max(states[-1].header.stamp.sec + states[-1].header.stamp.nanosec * 1e-9
               - (states[0].header.stamp.sec + states[0].header.stamp.nanosec * 1e-9), 1e-3)
    assert abs(states[-1].mech_energy_j) <= MECH_POWER_BOUND_W * span, states[-1].mech_energy_j
    return worst


@pytest.mark.integration
@pytest.mark.parametrize('index', range(3))
def test_graph_startup_publishes_no_valid_state_beyond_the_power_bound(index):
    worst = _check(_one_startup(index))
    print(f'start-up {index}: max |mech power| of a valid state {worst:.0f} W')


@pytest.mark.soak
def test_20_graph_startups_publish_no_valid_state_beyond_the_power_bound():
    worst = [_check(_one_startup(i)) for i in range(20)]
    print('max |mech power| of a valid state per start-up (W):', [round(x) for x in worst])
