"""The Figure 9.3 test sequence run on the simulator core (kite_sim.plant, no DDS), sampled through
the simulated Phidgets as the real winch would be: a WinchRecord for identify.py."""
from __future__ import annotations

from typing import Tuple

import numpy as np

from kite_model.phidgets import current_from_1122_ratio, motor_angle_from_counts
from kite_model.rc_pulse import pulse_from_voltage
from kite_tools.analysis import identification_sequence as test_sequence
from kite_tools.analysis import identify

COUNT_RAD = motor_angle_from_counts(1)


def _pulse(volts: float, battery_v: float) -> float:
    return pulse_from_voltage(volts, battery_v, 1000.0, 2000.0)[0]


def run_sequence_in_sim(scenario: str = 'baseline', dt_s: float = 0.004,
                        loaded: bool = True) -> Tuple[identify.WinchRecord, float]:
    """loaded: the storage drive steps through test_sequence.STORAGE_LOAD_V, a known load."""
    from kite_sim.plant import Plant
    from kite_sim.scenario import load_scenario
    plant = Plant(load_scenario(scenario))
    plant.release_cable()  # the no-load test: nothing on the cable but the storage drum behind the capstan
    t_enc, pos, t_an, cur, t_tr, volts, tension = [], [], [], [], [], [], []
    end = test_sequence.duration_s()
    while plant.t < end:
        truth = plant.truth()
        vb = truth.battery_voltage_v
        storage_v = test_sequence.storage_voltage_at(plant.t) if loaded else 0.0
        plant.set_pulses(_pulse(test_sequence.voltage_at(plant.t), vb), _pulse(storage_v, vb))
        plant.step(dt_s)
        for ev in plant.encoder_events():
            t_enc.append(ev.event_time_s)
            pos.append(ev.position)
        a = plant.analog()
        truth = plant.truth()
        t_an.append(plant.t)
        cur.append(current_from_1122_ratio(a.main_current_ratio))
        t_tr.append(plant.t)
        volts.append(truth.main_voltage_v)
        # the cable's pull on the capstan other than the main motor: tension plus the storage drive
        tension.append(truth.tension_n + storage_force_per_a() * truth.storage_current_a)
    tm, w = identify.speed_from_angle(np.array(t_enc), np.array(pos) * COUNT_RAD)
    rec = identify.WinchRecord(tm, np.interp(tm, t_tr, volts), np.interp(tm, t_an, cur), w,
                               np.interp(tm, t_tr, tension))
    return rec, _k()


def storage_force_per_a() -> float:
    """N of cable pull per A of storage current: k_s K_t,s with k_s = pulley ratio / drum radius."""
    from kite_model.winch import THESIS_WINCH as W
    return W.storage_pulley_ratio / W.drum_radius_empty_m * W.storage.k_t_nm_per_a


def _k() -> float:
    from kite_model.winch import THESIS_WINCH
    return THESIS_WINCH.k
