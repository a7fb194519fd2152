"""The driver's parameters (ParamSpec, units in the names) and the SafetySettings built from them.

Plain Python: the node declares these; docs/driver.md has the same table.
"""
from __future__ import annotations

from typing import Any, List, Mapping, Tuple

from kite_common.params import ParamSpec
from kite_common.realtime import realtime_spec
from kite_model.phidgets import COUNTS_PER_REV
from kite_model.winch import THESIS_WINCH
from kite_winch_driver.conversions import ChannelLimits
from kite_winch_driver.safety import SafetySettings

_D = SafetySettings()
_W = THESIS_WINCH

DRIVER_PARAMS: Tuple[ParamSpec, ...] = (
    ParamSpec('backend', 'sim', 'hardware backend (entry point in kite_winch_driver.backends), used at configure',
              choices=('sim', 'phidget')),
    realtime_spec(30),   # the last line of safety: its watchdog must fire on time
    ParamSpec('autostart', True, 'configure and activate on start-up (retrying configure until it succeeds)'),
    ParamSpec('configure_retry_s', 2.0, 'autostart: seconds between configure attempts', 0.1, 60.0),
    ParamSpec('watchdog_timeout_s', _D.watchdog_s, 'command older than this: neutral, latched until arm', 0.02, 0.5),
    ParamSpec('servo_frame_s', _D.frame_s, 'R/C servo frame period (50 Hz)', 0.005, 0.1, read_only=True),
    ParamSpec('main_peak_current_a', _D.main_peak_a, 'main drive peak current trip', 1.0, 50.0),
    ParamSpec('main_peak_readings', _D.main_peak_readings,
              'consecutive main current readings above the peak that trip (125 Hz: 4 = 24-32 ms)', 1, 25),
    ParamSpec('main_continuous_current_a', _D.main_cont_a, 'main drive continuous current (I^2t reference)',
              1.0, 29.0),
    ParamSpec('main_thermal_time_constant_s', _D.main_thermal_time_constant_s,
              'I^2t: time constant of the heating model (RMS current over about this long vs the continuous '
              'rating)', 1.0, 7200.0),
    ParamSpec('storage_speed_limit_radps', _D.storage_speed_limit_radps, 'storage motor over-speed trip',
              10.0, 5000.0),
    ParamSpec('storage_speed_hold_s', _D.storage_speed_hold_s, 'time above the speed limit before the trip',
              0.0, 5.0),
    ParamSpec('storage_unloaded_current_a', _D.storage_unloaded_current_a,
              'storage drive driven but drawing less than this: belt slip / runaway trip (0: off)', 0.0, 5.0),
    ParamSpec('storage_unloaded_voltage_v', _D.storage_unloaded_voltage_v,
              'storage voltage above which the unloaded check applies', 0.5, 24.0),
    ParamSpec('storage_unloaded_hold_s', _D.storage_unloaded_hold_s, 'time unloaded before the trip', 0.05, 10.0),
    ParamSpec('storage_resistance_ohm', _W.storage.resistance_ohm, 'storage motor resistance (speed estimate)',
              0.01, 10.0),
    ParamSpec('storage_k_e_vs_per_rad', _W.storage.k_e_vs_per_rad, 'storage motor back-emf constant', 1e-4, 1.0),
    ParamSpec('storage_speed_lag_s', _D.storage_speed_lag_s,
              'speed estimate: a reading may reflect any storage voltage applied this long before it', 0.0, 2.0),
    ParamSpec('battery_min_v', _D.battery_min_v, 'battery under-voltage trip', 0.0, 30.0),
    ParamSpec('battery_hold_s', _D.battery_hold_s, 'time below the minimum before the trip', 0.0, 60.0),
    ParamSpec('battery_rearm_margin_v', _D.battery_rearm_margin_v, 'rearm needs battery_min_v + this', 0.0, 10.0),
    ParamSpec('encoder_stale_s', _D.encoder_stale_s, 'no encoder event this long while current flows: trip',
              0.02, 10.0),
    ParamSpec('encoder_stale_current_a', _D.encoder_stale_current_a, 'current above which the encoder must move',
              0.0, 29.0),
    ParamSpec('sensor_timeout_s', _D.sensor_timeout_s, 'no analog reading this long: device detached', 0.02, 10.0),
    ParamSpec('sensor_stuck_s', _D.sensor_stuck_s, 'a current reading unchanged this long while its drive changes: '
              'sensor stuck', 0.1, 10.0),
    ParamSpec('sensor_stuck_voltage_v', _D.sensor_stuck_voltage_v,
              'applied voltage change that must move a working current reading', 0.5, 48.0),
    ParamSpec('sensor_stuck_speed_radps', _D.sensor_stuck_speed_radps,
              'main motor speed change that must move a working main current reading', 1.0, 2000.0),
    ParamSpec('current_ratio_min', _D.current_ratio_min, '1122 valid voltage ratio, low end', 0.0, 0.5),
    ParamSpec('current_ratio_max', _D.current_ratio_max, '1122 valid voltage ratio, high end', 0.5, 1.0),
    ParamSpec('battery_sensor_min_v', _D.battery_sensor_min_v, '1135 valid sensor volts, low end', 0.0, 2.5),
    ParamSpec('battery_sensor_max_v', _D.battery_sensor_max_v, '1135 valid sensor volts, high end', 2.5, 5.0),
    ParamSpec('pulse_slew_us_per_s', _D.slew_us_per_s, 'pulse slew limit in normal operation', 10.0, 100000.0),
    ParamSpec('main_pulse_min_us', 1000.0, 'main drive pulse limit, low (full reverse)', 1000.0, 1499.0),
    ParamSpec('main_pulse_max_us', 2000.0, 'main drive pulse limit, high (full forward)', 1501.0, 2000.0),
    ParamSpec('storage_pulse_min_us', 1250.0, 'storage drive pulse limit, low (-12 V of 24 V)', 1000.0, 1499.0),
    ParamSpec('storage_pulse_max_us', 1750.0, 'storage drive pulse limit, high (+12 V of 24 V)', 1501.0, 2000.0),
    ParamSpec('storage_overdrive_min_us', 1000.0, 'storage launch overdrive limit, low', 1000.0, 1499.0),
    ParamSpec('storage_overdrive_max_us', 2000.0, 'storage launch overdrive limit, high', 1501.0, 2000.0),
    ParamSpec('storage_overdrive_max_s', _D.overdrive_max_s, 'longest storage overdrive window', 0.0, 5.0),
    ParamSpec('storage_overdrive_cooldown_s', _D.overdrive_cooldown_s, 'time before another overdrive window',
              0.0, 600.0),
    ParamSpec('counts_per_rev', COUNTS_PER_REV, 'encoder counts per motor revolution', 1, 1000000),
    ParamSpec('motor_k_t_nm_per_a', _W.main.k_t_nm_per_a, 'main motor torque constant (joint effort)', 1e-4, 1.0),
    ParamSpec('joint_name', 'capstan_motor', 'JointState name of the main motor', read_only=True),
    ParamSpec('battery_publish_period_s', 0.1, '/winch/battery period', 0.01, 10.0),
)


def safety_settings(v: Mapping[str, Any]) -> Tuple[SafetySettings, List[str]]:
    """SafetySettings from parameter values, with notes where a combination had to be made consistent."""
    notes = []
    od_lo, od_hi = v['storage_overdrive_min_us'], v['storage_overdrive_max_us']
    if od_lo > v['storage_pulse_min_us'] or od_hi < v['storage_pulse_max_us']:
        od_lo, od_hi = min(od_lo, v['storage_pulse_min_us']), max(od_hi, v['storage_pulse_max_us'])
        notes.append(f'storage overdrive limits widened to [{od_lo:g}, {od_hi:g}] us to contain the normal limits')
    settings = SafetySettings(
        watchdog_s=v['watchdog_timeout_s'], frame_s=v['servo_frame_s'],
        main_peak_a=v['main_peak_current_a'], main_peak_readings=int(v['main_peak_readings']),
        main_cont_a=v['main_continuous_current_a'], main_thermal_time_constant_s=v['main_thermal_time_constant_s'],
        storage_speed_limit_radps=v['storage_speed_limit_radps'], storage_speed_hold_s=v['storage_speed_hold_s'],
        storage_unloaded_current_a=v['storage_unloaded_current_a'],
        storage_unloaded_voltage_v=v['storage_unloaded_voltage_v'],
        storage_unloaded_hold_s=v['storage_unloaded_hold_s'],
        storage_resistance_ohm=v['storage_resistance_ohm'], storage_k_e_vs_per_rad=v['storage_k_e_vs_per_rad'],
        storage_speed_lag_s=v['storage_speed_lag_s'],
        battery_min_v=v['battery_min_v'], battery_hold_s=v['battery_hold_s'],
        battery_rearm_margin_v=v['battery_rearm_margin_v'],
        encoder_stale_s=v['encoder_stale_s'], encoder_stale_current_a=v['encoder_stale_current_a'],
        sensor_timeout_s=v['sensor_timeout_s'], sensor_stuck_s=v['sensor_stuck_s'],
        sensor_stuck_voltage_v=v['sensor_stuck_voltage_v'], sensor_stuck_speed_radps=v['sensor_stuck_speed_radps'],
        counts_per_rev=int(v['counts_per_rev']),
        current_ratio_min=v['current_ratio_min'], current_ratio_max=v['current_ratio_max'],
        battery_sensor_min_v=v['battery_sensor_min_v'], battery_sensor_max_v=v['battery_sensor_max_v'],
        slew_us_per_s=v['pulse_slew_us_per_s'],
        main_limits=ChannelLimits(v['main_pulse_min_us'], v['main_pulse_max_us']),
        storage_limits=ChannelLimits(v['storage_pulse_min_us'], v['storage_pulse_max_us'], od_lo, od_hi),
        overdrive_max_s=v['storage_overdrive_max_s'], overdrive_cooldown_s=v['storage_overdrive_cooldown_s'])
    return settings, notes
