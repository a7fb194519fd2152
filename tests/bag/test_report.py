"""kite report: the figures of thesis 10.24-10.32 with mode bands, and the summary's numbers are the
bag's (totals from /winch/state energies, cycles from /controller/status, faults from flags)."""
import json
import math

from bagtools import Msgs, write_bag

from kite_control.bag.mcap_reader import open_bag
from kite_tools.analysis.report import build_report, mode_bands

STATE = 'kite_interfaces/msg/WinchState'
STATUS = 'kite_interfaces/msg/ControllerStatus'
GLIDER = 'kite_interfaces/msg/GliderState'
SENSORS = 'kite_interfaces/msg/WinchSensors'
CYCLE = 'kite_interfaces/msg/CycleStats'


def _bag(folder):
    msgs = Msgs(STATE, STATUS, GLIDER, SENSORS)
    items, t0 = [], 1_000_000_000_000
    for k in range(600):  # 60 s at 10 Hz: reel-out 30 s at 100 W, reel-in 30 s at -20 W
        t = k * 0.1
        out = t < 30
        mech = 100.0 * min(t, 30) - 20.0 * max(0.0, t - 30)
        # the first 0.3 s: a start-up transient (issue 22): not valid, then `valid` with 1 MW (an older
        # estimator): neither its energy, nor its battery voltage nor its tension may count
        transient = k < 5
        mech += 5e5 if transient else 0.0
        items.append(('/winch/state', STATE, msgs.make(STATE, cable_length_m=50 + (t if out else 60 - t),
                       mech_power_w=1e6 if transient else 100.0 if out else -20.0, mech_energy_j=mech,
                       elec_energy_generated_j=0.6 * mech, valid=k >= 3,
                       battery_voltage_v=5.0 if transient else 24.0 - (2.0 if 10 < t < 11 else 0.0),
                       tension_n=5e4 if transient else 80.0 if out else 10.0),
                      t0 + k * 100_000_000))
        cyc = [msgs.make(CYCLE, index=1, duration_s=60.0, mech_energy_j=2400.0, efficiency=0.6)] if t > 59 else []
        items.append(('/controller/status', STATUS, msgs.make(STATUS, mode=4, phase=1 if out else 2, cycles=cyc,
                                                              last_cycle=cyc[0] if cyc else msgs.make(CYCLE)),
                      t0 + k * 100_000_000 + 1))
        items.append(('/glider/state', GLIDER, msgs.make(GLIDER, relative_altitude_m=30.0 + t,
                                                         pitch_rad=math.radians(20 if out else 1)),
                      t0 + k * 100_000_000 + 2))
        items.append(('/winch/sensors', SENSORS, msgs.make(SENSORS, fault_flags=16 if 10 < t < 11 else 0),
                      t0 + k * 100_000_000 + 3))
    write_bag(folder, msgs, items)


def test_report_figures_and_summary(tmp_path):
    _bag(str(tmp_path / 'b'))
    out = tmp_path / 'rep'
    s = build_report(open_bag(str(tmp_path / 'b')), str(out))
    assert set(s['figures']) >= {'voltages.png', 'currents.png', 'powers.png', 'cable_position.png',
                                 'cable_speed.png', 'tension.png', 'battery.png', 'glider_altitude.png',
                                 'glider_pitch.png'}
    for name in s['figures']:
        assert (out / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    tot = s['totals']
    assert abs(tot['mech_energy_j'] - (3000 - 100 * 0.5 - 20 * 29.9)) < 1e-6     # from the first counted state
    assert abs(tot['efficiency'] - 0.6) < 1e-9
    assert abs(tot['duration_s'] - 59.9) < 1e-6 and tot['min_battery_v'] == 22.0 and tot['max_tension_n'] == 80.0
    assert tot['states_not_counted'] == 5 and abs(tot['counted_s'] - 59.4) < 1e-6
    assert [c['index'] for c in s['cycles']] == [1] and s['cycles'][0]['mech_energy_j'] == 2400.0
    assert [m['mode'] for m in s['modes']] == ['REEL_OUT', 'REEL_IN']
    assert abs(s['modes'][0]['end_s'] - 30.0) < 0.11
    faults = [f['what'] for f in s['faults'] if f['source'] == 'winch_driver']
    assert faults == ['UNDERVOLTAGE', 'cleared']
    md = (out / 'summary.md').read_text()
    assert '| 1 |' in md and 'UNDERVOLTAGE' in md and '60.0 %' in md
    assert json.loads((out / 'summary.json').read_text())['cycles'][0]['index'] == 1


def test_mode_bands_join_runs():
    assert mode_bands([0, 1, 2, 3, 4], ['A', 'A', 'B', 'B', 'A']) == [(0, 2, 'A'), (2, 4, 'B'), (4, 4, 'A')]
