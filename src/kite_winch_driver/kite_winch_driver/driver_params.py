"""The driver's parameters (ParamSpec, units in the names) and the SafetySettings built from them.

The safety limits and the `winch.*` block are the fields of SafetySettings (specs_from_dataclass); the
node's own few are listed here. Plain Python: the node declares these; docs/driver.md has the same table.
"""
from __future__ import annotations

from typing import Any, List, Mapping, Tuple

from kite_common.params import ParamSpec, dataclass_from_values, specs_from_dataclass
from kite_common.realtime import realtime_spec
from kite_winch_driver.cable_reference import CableSettings
from kite_winch_driver.safety_settings import SafetySettings

NODE_PARAMS: Tuple[ParamSpec, ...] = (
    ParamSpec('backend', 'sim', 'hardware backend (entry point in kite_winch_driver.backends), used at configure',
              choices=('sim', 'phidget')),
    realtime_spec(30),   # the last line of safety: its watchdog must fire on time
    ParamSpec('autostart', True, 'configure and activate on start-up (retrying configure until it succeeds)'),
    ParamSpec('configure_retry_s', 2.0, 'autostart: seconds between configure attempts', 0.1, 60.0),
)
PUBLISH_PARAMS: Tuple[ParamSpec, ...] = (
    ParamSpec('joint_name', 'capstan_motor', 'JointState name of the main motor', read_only=True),
    ParamSpec('battery_publish_period_s', 0.1, '/winch/battery period', 0.01, 10.0),
)
# the SafetySettings field `winch` gives the shared block, as specs_from_dataclass(WinchSettings, 'winch.')
DRIVER_PARAMS: Tuple[ParamSpec, ...] = (*NODE_PARAMS, *specs_from_dataclass(SafetySettings), *PUBLISH_PARAMS,
                                        *specs_from_dataclass(CableSettings, 'cable.'))


def safety_settings(v: Mapping[str, Any]) -> Tuple[SafetySettings, List[str]]:
    """SafetySettings from parameter values, with notes where a combination had to be made consistent."""
    values, notes = dict(v), []
    od_lo, od_hi = v['storage_overdrive_min_us'], v['storage_overdrive_max_us']
    if od_lo > v['storage_pulse_min_us'] or od_hi < v['storage_pulse_max_us']:
        od_lo, od_hi = min(od_lo, v['storage_pulse_min_us']), max(od_hi, v['storage_pulse_max_us'])
        values['storage_overdrive_min_us'], values['storage_overdrive_max_us'] = od_lo, od_hi
        notes.append(f'storage overdrive limits widened to [{od_lo:g}, {od_hi:g}] us to contain the normal limits')
    return dataclass_from_values(SafetySettings, values), notes


def cable_settings(v: Mapping[str, Any]) -> CableSettings:
    return dataclass_from_values(CableSettings, v, 'cable.')
