"""A WinchRecord (identify.py's input) from a bag: /winch/sensors for voltage, current and the
encoder, and the tension from /sim/truth when the bag has it (the simulator) — real winches
have no tension sensor, so the no-load test applies."""
from __future__ import annotations

import numpy as np

from kite_control.bag.decode import Decoder, columns
from kite_control.bag.identify import WinchRecord, speed_from_angle
from kite_control.bag.mcap_reader import BagReader
from kite_control.bag.sim_test import storage_force_per_a
from kite_control.bag.storage import BagError

SENSORS = '/winch/sensors'
TRUTH = '/sim/truth'


def record_from_bag(bag: BagReader, use_truth_tension: bool = True) -> WinchRecord:
    names = {t.name: t.message_count for t in bag.topics()}
    if not names.get(SENSORS):
        raise BagError(f'{bag.path}: no {SENSORS} messages: record the winch driver during the test')
    dec = Decoder(bag)
    s = columns(bag, SENSORS, ['encoder_event_time_s', 'motor_angle_rad', 'main_current_a',
                               'main_applied_voltage_v', 'storage_current_a'], dec)
    t_log = (s['t_ns'] - s['t_ns'][0]) * 1e-9
    # speed from the device's own event times (8 ms apart while the motor turns), placed on the
    # receive-time axis like everything else
    tm_dev, w = speed_from_angle(s['encoder_event_time_s'], s['motor_angle_rad'])
    t_mid = np.interp(tm_dev, s['encoder_event_time_s'], t_log)
    # the voltage is held between commands: take the one in force at each instant (no interpolation)
    idx = np.clip(np.searchsorted(t_log, t_mid, side='right') - 1, 0, len(t_log) - 1)
    volts, current = s['main_applied_voltage_v'][idx], np.interp(t_mid, t_log, s['main_current_a'])
    t_axis, tension = t_mid, None
    if use_truth_tension and names.get(TRUTH):
        tr = columns(bag, TRUTH, ['sim_time_s', 'tension_n'], dec)
        tr_log = (tr['t_ns'] - s['t_ns'][0]) * 1e-9
        # a simulator that falls behind the wall clock (a loaded machine) would look like a heavier
        # winch: measure time in plant seconds, mapped from the receive time through /sim/truth
        t_axis = np.interp(t_mid, tr_log, tr['sim_time_s'])
        tension = np.interp(t_mid, tr_log, tr['tension_n'])
        # the storage drum pulls on the same cable (the sim couples it): a known load as well
        tension = tension + storage_force_per_a() * np.interp(t_mid, t_log, s['storage_current_a'])
    keep = np.concatenate([[True], np.diff(t_axis) > 0])  # strictly increasing time for the fits
    return WinchRecord(t_axis[keep], volts[keep], current[keep], w[keep],
                       None if tension is None else tension[keep])
