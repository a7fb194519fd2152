"""Scenarios: YAML files of the plant's settings (keys and units in src/kite_sim/scenarios/README.md),
with dotted overrides ("wind.speed_mps=24") and errors that name the file, line and key.

`controller:` and `estimator:` are carried opaquely for kite_control (its batch runner reads them).
"""
from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional

import yaml

from kite_common.yamlfile import ConfigError, YamlDoc, load_yaml
from kite_model.winch import GEAR_PRESETS, THESIS_WINCH, WinchParams
from kite_sim import aerodynamics
from kite_sim.autopilot import AutopilotGains
from kite_sim.battery import BatteryParams
from kite_sim.dc_motor import MOTOR_MODELS
from kite_sim.sabertooth import SabertoothParams
from kite_sim.sensors import AnalogParams
from kite_sim.wind import WindParams

OPAQUE = ('controller', 'estimator')


def _num(lo: float, hi: float, integer: bool = False, nullable: bool = False) -> Callable[[Any], Optional[str]]:
    def check(v):
        if v is None and nullable:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            return f'expected {"an integer" if integer else "a number"} in [{lo:g}, {hi:g}], got {v!r}'
        if not math.isfinite(v) or v < lo or v > hi:
            return f'{v!r} is out of range [{lo:g}, {hi:g}]'
        return None
    return check


def _choice(*choices: str) -> Callable[[Any], Optional[str]]:
    def check(v):
        return None if v in choices else f'{v!r} is not one of {", ".join(choices)}'
    return check


def _gear(v) -> Optional[str]:
    if isinstance(v, str):
        return None if v in GEAR_PRESETS else f'{v!r} is not a preset ({", ".join(GEAR_PRESETS)}) or a number'
    return _num(0.5, 20.0)(v)


def _triple(v) -> Optional[str]:
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        return f'expected a list of 3 numbers [N, E, D] in (m/s)^2/Hz, got {v!r}'
    for x in v:
        err = _num(0.0, 100.0)(x)
        if err:
            return err
    return None


def _gusts(v) -> Optional[str]:
    if not isinstance(v, list):
        return f'expected a list of {{start_s, duration_s, speed_mps}}, got {v!r}'
    for i, g in enumerate(v):
        if not isinstance(g, dict) or set(g) != {'start_s', 'duration_s', 'speed_mps'}:
            return f'gust {i}: expected keys start_s, duration_s, speed_mps, got {g!r}'
        for key, lo, hi in (('start_s', 0, 1e6), ('duration_s', 0.01, 1e4), ('speed_mps', -30, 30)):
            err = _num(lo, hi)(g[key])
            if err:
                return f'gust {i} {key}: {err}'
    return None


def _bool(v) -> Optional[str]:
    return None if isinstance(v, bool) else f'expected true or false, got {v!r}'


def _text(v) -> Optional[str]:
    return None if isinstance(v, str) else f'expected text, got {v!r}'


# section -> key -> (default, check). Units are in the key names; README.md documents each.
SCHEMA: Dict[str, Dict[str, tuple]] = {
    '': {'description': ('', _text), 'duration_s': (300.0, _num(0.1, 1e6))},
    'sim': {'step_s': (0.04, _num(1e-5, 0.05)), 'motor_model': ('quasi_static', _choice(*MOTOR_MODELS)),
            'start': ('ground', _choice('ground', 'airborne'))},
    'wind': {'speed_mps': (22.0, _num(0.0, 60.0)), 'noise_psd': ([0.0, 0.0, 0.0], _triple),
             'noise_sample_s': (0.04, _num(1e-3, 10.0)), 'ramp_to_mps': (None, _num(0.0, 60.0, nullable=True)),
             'ramp_start_s': (0.0, _num(0.0, 1e6)), 'ramp_duration_s': (0.0, _num(0.0, 1e6)),
             'seed': (1, _num(0, 2 ** 32 - 1, integer=True)), 'gusts': ([], _gusts)},
    'winch': {'gear_ratio': ('chain', _gear), 'capstan_radius_m': (0.021, _num(0.005, 0.2)),
              'battery_ocv_v': (25.4, _num(6.0, 60.0)), 'battery_resistance_ohm': (0.145, _num(0.0, 2.0)),
              'sabertooth_cont_a': (25.0, _num(1.0, 100.0)), 'sabertooth_peak_a': (50.0, _num(1.0, 200.0)),
              'rc_timeout_s': (0.1, _num(0.0, 5.0)), 'storage_drum': (True, _bool)},
    'glider': {'preset': ('aerosonde', _choice(*aerodynamics.PRESETS)),
               'mass_kg': (None, _num(0.5, 50.0, nullable=True)), 'flap_rad': (0.0, _num(-0.5, 0.5)),
               'spoiler': (0.0, _num(0.0, 1.0)), 'ground_length_m': (30.0, _num(2.0, 2000.0)),
               'airborne_length_m': (100.0, _num(5.0, 2000.0)), 'airborne_theta_deg': (40.0, _num(0.0, 85.0)),
               'pitch_setpoint_deg': (5.0, _num(-30.0, 45.0)), 'ground_pitch_max_deg': (15.0, _num(0.0, 30.0))},
    'glider.autopilot': {f.name: (f.default, _num(0.05, 1.0) if f.name == 'surface_limit_rad' else _num(0.0, 50.0))
                         for f in fields(AutopilotGains)},
    'tether': {'cable_kg_per_m': (0.003, _num(0.0, 0.1)), 'diameter_m': (0.002, _num(0.0, 0.05)),
               'drag_coefficient': (1.0, _num(0.0, 3.0))},
    'sensors': {'current_noise_a': (0.25, _num(0.0, 10.0)), 'voltage_noise_v': (0.05, _num(0.0, 5.0)),
                'ratio_step': (0.001, _num(0.0, 0.1)), 'volts_step': (0.005, _num(0.0, 0.5)),
                'seed': (7, _num(0, 2 ** 32 - 1, integer=True)),
                # the prototype is not the datasheet: what kite calibrate and kite preflight find
                'main_current_offset_a': (0.0, _num(-10.0, 10.0)), 'main_current_gain': (1.0, _num(0.5, 1.5)),
                'storage_current_offset_a': (0.0, _num(-10.0, 10.0)), 'storage_current_gain': (1.0, _num(0.5, 1.5)),
                'battery_offset_v': (0.0, _num(-5.0, 5.0)), 'battery_gain': (1.0, _num(0.5, 1.5)),
                'main_current_reversed': (False, _bool), 'storage_current_reversed': (False, _bool),
                'encoder_reversed': (False, _bool)},
    'site': {'lat_deg': (-27.56, _num(-90.0, 90.0)), 'lon_deg': (151.95, _num(-180.0, 180.0)),
             'alt_m': (690.0, _num(-500.0, 9000.0))},
}


def scenario_dirs() -> List[Path]:
    """Where named scenarios are looked up: $KITE_SIM_SCENARIOS, the source tree (when running from it,
    so edits there count), then the installed share."""
    dirs = []
    env = os.environ.get('KITE_SIM_SCENARIOS')
    if env:
        dirs.append(Path(env))
    dirs.append(Path(__file__).resolve().parent.parent / 'scenarios')
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory('kite_sim')) / 'scenarios')
    except Exception:  # noqa: BLE001 - not installed / no ament index: fall back to the source tree
        pass
    return [d for d in dirs if d.is_dir()]


def list_scenarios() -> List[str]:
    names = set()
    for d in scenario_dirs():
        names.update(p.stem for p in d.glob('*.yaml'))
    return sorted(names)


def find_scenario(name_or_path: str) -> str:
    p = Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or os.sep in name_or_path:
        return str(p)
    for d in scenario_dirs():
        cand = d / f'{name_or_path}.yaml'
        if cand.is_file():
            return str(cand)
    raise ConfigError(name_or_path, f'no such scenario; known: {", ".join(list_scenarios()) or "none"}')


@dataclass
class Scenario:
    """A validated scenario. `raw` is the nested dict with every default filled in."""
    name: str
    path: str
    raw: Dict[str, Any]

    def get(self, dotted: str) -> Any:
        node: Any = self.raw
        for part in dotted.split('.'):
            node = node[part]
        return node

    @property
    def duration_s(self) -> float:
        return float(self.raw['duration_s'])

    @property
    def controller(self) -> Dict[str, Any]:
        return self.raw.get('controller') or {}

    @property
    def estimator(self) -> Any:
        return self.raw.get('estimator')

    def wind_params(self) -> WindParams:
        w = self.raw['wind']
        ramp = w['ramp_to_mps']
        return WindParams(speed_mps=float(w['speed_mps']), noise_psd=tuple(float(x) for x in w['noise_psd']),
                          noise_sample_s=float(w['noise_sample_s']),
                          ramp_to_mps=float('nan') if ramp is None else float(ramp),
                          ramp_start_s=float(w['ramp_start_s']), ramp_duration_s=float(w['ramp_duration_s']),
                          seed=int(w['seed']),
                          gusts=tuple((g['start_s'], g['duration_s'], g['speed_mps']) for g in w['gusts']))

    def winch_params(self) -> WinchParams:
        w = self.raw['winch']
        gr = w['gear_ratio']
        gr = GEAR_PRESETS[gr] if isinstance(gr, str) else float(gr)
        from dataclasses import replace
        return replace(THESIS_WINCH, gear_ratio=gr, capstan_radius_m=float(w['capstan_radius_m']))

    def battery_params(self) -> BatteryParams:
        w = self.raw['winch']
        return BatteryParams(ocv_v=float(w['battery_ocv_v']), resistance_ohm=float(w['battery_resistance_ohm']))

    def sabertooth_params(self) -> SabertoothParams:
        w = self.raw['winch']
        return SabertoothParams(cont_a=float(w['sabertooth_cont_a']), peak_a=float(w['sabertooth_peak_a']),
                                rc_timeout_s=float(w['rc_timeout_s']))

    def glider_params(self) -> aerodynamics.GliderParams:
        g = self.raw['glider']
        base = aerodynamics.PRESETS[g['preset']]
        if g['mass_kg'] is not None:
            from dataclasses import replace
            base = replace(base, mass_kg=float(g['mass_kg']), label=base.label + f', mass {g["mass_kg"]} kg')
        return base

    def autopilot_gains(self) -> AutopilotGains:
        return AutopilotGains.from_mapping(self.raw['glider']['autopilot'])

    def analog_params(self) -> AnalogParams:
        s = self.raw['sensors']
        errors = {k: float(s[k]) for k in ('main_current_offset_a', 'main_current_gain', 'storage_current_offset_a',
                                           'storage_current_gain', 'battery_offset_v', 'battery_gain')}
        return AnalogParams(current_noise_a=float(s['current_noise_a']), voltage_noise_v=float(s['voltage_noise_v']),
                            ratio_step=float(s['ratio_step']), volts_step=float(s['volts_step']),
                            seed=int(s['seed']), main_current_reversed=bool(s['main_current_reversed']),
                            storage_current_reversed=bool(s['storage_current_reversed']), **errors)

    @property
    def encoder_reversed(self) -> bool:
        """sensors.encoder_reversed: the encoder counts down while the cable pays out."""
        return bool(self.raw['sensors']['encoder_reversed'])


def _section(root: Dict[str, Any], section: str) -> Dict[str, Any]:
    """The (nested) mapping of a SCHEMA section: '' is the top level, 'glider.autopilot' glider's autopilot."""
    node = root
    for part in section.split('.') if section else ():
        node = node.setdefault(part, {})
    return node


def _subsections(section: str) -> List[str]:
    """The direct sub-sections' own names ('autopilot' for 'glider')."""
    prefix = section + '.' if section else ''
    return [s[len(prefix):] for s in SCHEMA if s.startswith(prefix) and s and '.' not in s[len(prefix):]]


def _defaults() -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for section, keys in SCHEMA.items():
        target = _section(out, section)
        for k, (default, _) in keys.items():
            target[k] = copy.deepcopy(default)
    out['controller'] = {}
    out['estimator'] = None
    return out


def _validate_section(doc: YamlDoc, section: str, data: Dict[str, Any], merged: Dict[str, Any]) -> None:
    keys, subs = SCHEMA[section], _subsections(section)
    prefix = section + '.'
    doc.check_keys(data, set(keys) | set(subs), prefix=prefix)
    for k, v in data.items():
        if k in subs:
            if not isinstance(v, dict):
                raise doc.error(prefix + k, f'expected a mapping of {", ".join(SCHEMA[prefix + k])}, got {v!r}')
            _validate_section(doc, prefix + k, v, merged)
            continue
        err = keys[k][1](v)
        if err:
            raise doc.error(prefix + k, err)
        _section(merged, section)[k] = v


def _validate_into(doc: YamlDoc, data: Dict[str, Any], merged: Dict[str, Any]) -> None:
    allowed_top = set(SCHEMA['']) | set(_subsections('')) | set(OPAQUE)
    doc.check_keys(data, allowed_top)
    for key, value in data.items():
        if key in OPAQUE:
            merged[key] = copy.deepcopy(value)
        elif key in SCHEMA['']:
            err = SCHEMA[''][key][1](value)
            if err:
                raise doc.error(key, err)
            merged[key] = value
        else:
            if not isinstance(value, dict):
                raise doc.error(key, f'expected a mapping of {", ".join(SCHEMA[key])}, got {value!r}')
            _validate_section(doc, key, value, merged)


def _apply_override(path: str, merged: Dict[str, Any], text: str) -> None:
    if '=' not in text:
        raise ConfigError(path, f"override {text!r}: expected key=value, e.g. wind.speed_mps=24")
    key, _, value_text = text.partition('=')
    key = key.strip()
    try:
        value = yaml.safe_load(value_text) if value_text.strip() else None
    except yaml.YAMLError:
        raise ConfigError(path, f'override {text!r}: value is not valid YAML', key=key) from None
    parts = key.split('.')
    if parts[0] in OPAQUE:
        node = merged
        for p in parts[:-1]:
            if not isinstance(node.get(p), dict):
                node[p] = {}
            node = node[p]
        node[parts[-1]] = value
        return
    section, name = '.'.join(parts[:-1]), parts[-1]
    spec = SCHEMA.get(section, {}).get(name)
    if spec is None:
        known = [k for k in SCHEMA['']] + [f'{s}.{k}' for s in SCHEMA if s for k in SCHEMA[s]]
        raise ConfigError(path, f'override {text!r}: unknown key; known: {", ".join(known)}', key=key)
    err = spec[1](value)
    if err:
        raise ConfigError(path, f'override {text!r}: {err}', key=key)
    _section(merged, section)[name] = value


def load_scenario(name_or_path: str, overrides: Iterable[str] = ()) -> Scenario:
    """Load a scenario by name (src/kite_sim/scenarios/<name>.yaml or the installed share) or path."""
    path = find_scenario(name_or_path)
    doc = load_yaml(path)
    merged = _defaults()
    _validate_into(doc, doc.data, merged)
    for text in overrides:
        _apply_override(path, merged, text)
    w = merged['wind']
    if w['ramp_to_mps'] is not None and w['ramp_duration_s'] < 0:
        raise doc.error('wind.ramp_duration_s', 'must be >= 0')
    if merged['winch']['sabertooth_peak_a'] < merged['winch']['sabertooth_cont_a']:
        raise doc.error('winch.sabertooth_peak_a', 'must be >= winch.sabertooth_cont_a')
    return Scenario(name=Path(path).stem, path=path, raw=merged)
