"""A WinchRecord (identify.py's input) from a bag, on the encoder's own (device) clock.

Only what a field recording holds is used: /winch/sensors (encoder angle and device event times,
currents, battery, applied voltages) and, where the bag has them, the servo frames (/hw/servo: the
pulses the driver wrote, stamped when written). Nothing from /sim/truth.

Why the device clock: receive times carry the DDS and scheduling jitter of a loaded machine (tens of
ms), and a simulator that falls behind the wall clock makes the winch look heavier; the mechanical time
constant is ~50 ms, so J would be off by tens of percent. The encoder's event times are the device's
(in the simulator: plant seconds) and the speed is taken between them. Every other signal is stamped
on the driver's clock; it is put on the device clock through the lower envelope of (receive stamp -
device event time) over the encoder events: the least delayed event is taken as on time, a rolling
minimum follows a drift between the clocks.

The load on the cable: with the tether off the capstan, the only pull is the storage drum's,
k_s K_t,s i_s (known in the simulator: sim_test.storage_force_per_a), used when the storage drive
was stepped (--loaded); otherwise there is no load signal (the no-load test).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from kite_control.bag.mcap_reader import BagReader
from kite_control.bag.storage import BagError
from kite_tools.analysis.decode import Decoder, columns
from kite_tools.analysis.identify import WinchRecord, speed_from_angle
from kite_tools.analysis.sequence_in_sim import storage_force_per_a

SENSORS = '/winch/sensors'
SERVO = '/hw/servo'
ENVELOPE_WINDOW_S = 2.0  # rolling minimum of the clock offset over this long


def _stamps(cols) -> np.ndarray:
    return cols['header.stamp.sec'] + cols['header.stamp.nanosec'] * 1e-9


def clock_offset(stamp_s: np.ndarray, device_s: np.ndarray, window_s: float = ENVELOPE_WINDOW_S):
    """(times, offsets): the lower envelope of stamp - device time, one value per window."""
    off = stamp_s - device_s
    if len(off) == 0:
        raise ValueError('no encoder events: the motor never turned (was the driver armed?)')
    bins = np.floor((stamp_s - stamp_s[0]) / window_s).astype(int)
    t_out, off_out = [], []
    for b in np.unique(bins):
        sel = bins == b
        k = np.argmin(off[sel])
        t_out.append(stamp_s[sel][k])
        off_out.append(off[sel][k])
    t_out, off_out = np.array(t_out), np.array(off_out)
    # a window whose least delayed event was still late must not pull the offset up: take the smaller
    # of each window and its neighbours (the clocks drift far less than that in a few seconds)
    if len(off_out) > 2:
        padded = np.concatenate([[off_out[0]], off_out, [off_out[-1]]])
        off_out = np.minimum(np.minimum(padded[:-2], padded[1:-1]), padded[2:])
    return t_out, off_out


def record_from_bag(bag: BagReader, loaded: Optional[bool] = None) -> WinchRecord:
    """loaded: the storage drive was stepped as a known load (None: decide from its applied voltage)."""
    names = {t.name: t.message_count for t in bag.topics()}
    if not names.get(SENSORS):
        raise BagError(f'{bag.path}: no {SENSORS} messages: record the winch driver during the test')
    dec = Decoder(bag)
    s = columns(bag, SENSORS, ['header.stamp.sec', 'header.stamp.nanosec', 'encoder_event_time_s', 'encoder_events',
                               'motor_angle_rad', 'main_current_a', 'storage_current_a', 'battery_voltage_v',
                               'main_applied_voltage_v', 'storage_applied_voltage_v'], dec)
    stamp = _stamps(s)
    new = np.concatenate([[True], np.diff(s['encoder_events']) > 0])  # a new encoder event in this message
    t_dev, angle = s['encoder_event_time_s'][new], s['motor_angle_rad'][new]
    order = np.argsort(t_dev, kind='stable')
    t_dev, angle, t_rx = t_dev[order], angle[order], stamp[new][order]
    env_t, env_off = clock_offset(t_rx, t_dev)

    def to_device(t_stamp):
        return t_stamp - np.interp(t_stamp, env_t, env_off)

    tm, w = speed_from_angle(t_dev, angle)
    if len(tm) < 20:
        raise ValueError(f'only {len(tm)} encoder intervals: the motor hardly turned (was the driver armed?)')
    dev_s = to_device(stamp)  # each sensor message on the device clock
    ok = np.isfinite(s['battery_voltage_v'])  # none before the first analog reading
    if not ok.any():
        raise ValueError(f'{bag.path}: no battery voltage reading in {SENSORS}')
    battery = np.interp(tm, dev_s[ok], s['battery_voltage_v'][ok])
    if names.get(SERVO):
        # the pulses as written, on the device clock; +-500 us = +-battery voltage (Figure 10.17)
        sv = columns(bag, SERVO, ['header.stamp.sec', 'header.stamp.nanosec', 'main_pulse_us', 'engaged'], dec)
        t_sv = to_device(_stamps(sv))
        on = (sv['engaged'] > 0) & np.isfinite(sv['main_pulse_us'])  # no pulses: the Sabertooth stops
        volts_sv = np.where(on, (np.nan_to_num(sv['main_pulse_us'], nan=1500.0) - 1500.0) / 500.0, 0.0)
        k = np.clip(np.searchsorted(t_sv, tm, side='right') - 1, 0, len(t_sv) - 1)
        volts = volts_sv[k] * battery
    else:  # the voltage the driver applied, held from the message that first shows it
        k = np.clip(np.searchsorted(dev_s, tm, side='right') - 1, 0, len(dev_s) - 1)
        volts = s['main_applied_voltage_v'][k]
    current = np.interp(tm, dev_s, s['main_current_a'])
    if loaded is None:
        loaded = float(np.ptp(s['storage_applied_voltage_v'])) > 1.0
    tension = storage_force_per_a() * np.interp(tm, dev_s, s['storage_current_a']) if loaded else None
    keep = np.concatenate([[True], np.diff(tm) > 0])  # strictly increasing time for the fits
    # the test starts with the first drive voltage: before it the winch may have been moved by other
    # forces (the simulated glider until the tether parts) that no signal here accounts for
    driven = np.flatnonzero(np.abs(volts) > 0.5)
    if len(driven) == 0:
        raise ValueError(f'{bag.path}: the main drive was never driven (no voltage above 0.5 V)')
    keep &= tm >= tm[driven[0]] - 0.1
    return WinchRecord(tm[keep], volts[keep], current[keep], w[keep], None if tension is None else tension[keep])
