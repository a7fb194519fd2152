"""The calibration `kite calibrate` wrote beside a profile, as the winch driver's parameters for `kite up`
(plain Python). `<profile>.calibration.yaml` is found beside the profile's real file; a profile may name
another one (`calibration: field.calibration.yaml`, relative to its folder) or none (`calibration: none`).
Only the driver's `calibration.*` parameters are taken, each checked against its range; `--set` still wins.
"""
from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple

from kite_common.params import check
from kite_common.yamlfile import ConfigError
from kite_tools.fieldday import calibration as cal

NODE = cal.DRIVER


def _specs():
    from kite_winch_driver.driver_params import DRIVER_PARAMS
    return {s.name: s for s in DRIVER_PARAMS if s.name.startswith('calibration.')}


def find(profile_path: str, named: Optional[str]) -> Tuple[str, bool]:
    """(path, named explicitly) of the calibration file for a profile ('' for none)."""
    if named is not None and not isinstance(named, str):
        raise ConfigError(profile_path, f"'calibration' must be a file name or none, got {named!r}", key='calibration')
    if named == 'none':
        return '', True
    if named:
        folder = os.path.dirname(os.path.realpath(profile_path))
        return os.path.normpath(os.path.join(folder, os.path.expanduser(named))), True
    return cal.path_for(profile_path), False


def load(profile_path: str, named: Optional[str] = None) -> Tuple[str, Dict[str, Any]]:
    """(path, driver parameters) of the profile's calibration; ('', {}) when there is none."""
    path, explicit = find(profile_path, named)
    if not path:
        return '', {}
    if not os.path.exists(path):
        if explicit:
            raise ConfigError(profile_path, f'calibration file {path} does not exist (run kite calibrate)',
                              key='calibration')
        return '', {}
    try:
        doc = cal.read(path)
    except (OSError, ValueError) as exc:   # yaml errors are ValueErrors too
        raise ConfigError(path, f'cannot read the calibration: {exc}') from exc
    specs, values = _specs(), {}
    for key, value in doc[NODE].items():
        spec = specs.get(key)
        if spec is None:
            raise ConfigError(path, f"unknown key; allowed: {', '.join(sorted(specs))}", key=f'{NODE}.{key}')
        why = check(spec, value)
        if why:
            raise ConfigError(path, why, key=f'{NODE}.{key}')
        values[key] = float(value)
    return path, values
