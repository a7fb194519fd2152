"""The controller node with `gain_schedule_file`: it loads the schedule, applies its set-points at the wind
estimate (the default 22 m/s before any estimate) on its first step, and refuses to start on a malformed file.
The tuned schedule flying 5 cycles on the full graph is benchmarks/tune_flight.py (run by bench_tune.py)."""
import pytest

from kite_control.control import schedule as S

from helpers.procs import start_node, wait_for

pytestmark = pytest.mark.integration

POINTS = [{'wind_mps': 20.0, 'set': {'adaptive.retrieve_tension_n': 14.0, 'adaptive.cable_max_m': 230.0}},
          {'wind_mps': 24.0, 'set': {'adaptive.retrieve_tension_n': 18.0, 'adaptive.cable_max_m': 210.0}}]


def test_the_node_loads_and_applies_a_schedule(tmp_path):
    path = tmp_path / 'schedule.yaml'
    S.dump(S.from_mapping({'points': POINTS}), str(path))
    proc = start_node('kite_control', 'controller', '-p', f'gain_schedule_file:={path}')
    try:
        assert wait_for(lambda: 'gain schedule at 22.0 m/s' in proc.output(), 60.0, poll_s=0.2), proc.output()
        out = proc.output()
        assert 'adaptive.retrieve_tension_n, adaptive.cable_max_m at 20, 24 m/s' in out
        assert "'adaptive.retrieve_tension_n': 16.0" in out and "'adaptive.cable_max_m': 220.0" in out
    finally:
        proc.stop()


def test_the_node_refuses_a_malformed_schedule(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('points:\n- {wind_mps: 22, set: {adaptive.no_such: 1.0}}\n')
    proc = start_node('kite_control', 'controller', '-p', f'gain_schedule_file:={path}')
    try:
        assert proc.wait(60.0) not in (None, 0), proc.output()
        assert 'unknown controller setting' in proc.output()
    finally:
        proc.stop()
