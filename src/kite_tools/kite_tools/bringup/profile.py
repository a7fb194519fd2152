"""`kite up` profiles: which nodes a graph has, their parameters and the safe shutdown order.

The `winch:` section (kite_model.winch_settings: gear ratio, capstan radius, motor constants, encoder counts)
is set once and given to every node as its `winch.*` parameters; a node's own `winch.*` entry wins. The
calibration `kite calibrate` wrote beside the profile (bringup.calibration_overlay) becomes the winch driver's
`calibration.*` parameters."""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Dict, List

from kite_common.params import check, specs_from_dataclass
from kite_common.yamlfile import ConfigError, YamlDoc, load_yaml
from kite_model.winch_settings import WinchSettings
from kite_tools.bringup import calibration_overlay

NODE_KEYS = {'name', 'package', 'executable', 'lifecycle', 'parameters', 'required'}
TOP_KEYS = {'description', 'nodes', 'shutdown_order', 'winch', 'calibration'}
WINCH_SPECS = {s.name: s for s in specs_from_dataclass(WinchSettings)}


@dataclass
class NodeSpec:
    name: str
    package: str
    executable: str
    lifecycle: bool = False
    required: bool = True
    parameters: Dict[str, Any] = field(default_factory=dict)


@dataclass
class Profile:
    path: str
    description: str
    nodes: List[NodeSpec]
    shutdown_order: List[str]
    winch: Dict[str, Any] = field(default_factory=dict)
    calibration_path: str = ''        # the calibration file loaded into the winch driver's parameters ('' none)

    def node(self, name: str) -> NodeSpec:
        return next(n for n in self.nodes if n.name == name)

    def has(self, name: str) -> bool:
        return any(n.name == name for n in self.nodes)

    def parameters_of(self, spec: NodeSpec) -> Dict[str, Any]:
        """A node's parameters with the profile's winch block under it (the node's own entries win)."""
        return {**{f'winch.{k}': v for k, v in self.winch.items()}, **spec.parameters}


def winch_problem(key: str, value: Any) -> str:
    """Why a `winch:` entry is refused ('' if it is good): the key and the range name the parameter."""
    spec = WINCH_SPECS.get(key)
    if spec is None:
        return f"unknown key; allowed: {', '.join(WINCH_SPECS)}"
    return check(spec, value) or ''


def _winch_block(doc: YamlDoc) -> Dict[str, Any]:
    block = doc.data.get('winch') or {}
    if not isinstance(block, dict):
        raise doc.error('winch', f"must be a mapping of {', '.join(WINCH_SPECS)}")
    for key, value in block.items():
        why = winch_problem(key, value)
        if why:
            raise doc.error(f'winch.{key}', why)
    return dict(block)


def profiles_dir() -> str:
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('kite_control'), 'profiles')
    except Exception:  # running from the source tree
        return os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'profiles')


def source_profiles_dir() -> str:
    """The profiles in the source tree (symlink install: profiles added since the last build)."""
    return os.path.join(os.path.dirname(os.path.realpath(__file__)), '..', '..', 'config', 'profiles')


def resolve(name_or_path: str) -> str:
    if os.path.exists(name_or_path):
        return name_or_path
    path = os.path.join(profiles_dir(), f'{name_or_path}.yaml')
    if not os.path.exists(path):
        path = os.path.join(source_profiles_dir(), f'{name_or_path}.yaml')
    if not os.path.exists(path):
        known = sorted(f[:-5] for f in os.listdir(profiles_dir()) if f.endswith('.yaml'))
        raise ConfigError(name_or_path, f'no such profile; known: {", ".join(known)}')
    return path


def load_profile(name_or_path: str) -> Profile:
    doc = load_yaml(resolve(name_or_path))
    doc.check_keys(doc.data, TOP_KEYS)
    raw_nodes = doc.data.get('nodes')
    if not isinstance(raw_nodes, list) or not raw_nodes:
        raise doc.error('nodes', 'must be a non-empty list of nodes')
    nodes = []
    for i, raw in enumerate(raw_nodes):
        key = f'nodes.{i}'
        if not isinstance(raw, dict):
            raise doc.error(key, 'each node must be a mapping with name, package, executable')
        doc.check_keys(raw, NODE_KEYS, key + '.')
        for must in ('name', 'package', 'executable'):
            if not isinstance(raw.get(must), str) or not raw[must]:
                raise doc.error(f'{key}.{must}' if must in raw else key, f"'{must}' must be a non-empty string")
        params = raw.get('parameters') or {}
        if not isinstance(params, dict):
            raise doc.error(f'{key}.parameters', 'must be a mapping of parameter names to values')
        nodes.append(NodeSpec(raw['name'], raw['package'], raw['executable'], bool(raw.get('lifecycle', False)),
                              bool(raw.get('required', True)), dict(params)))
    names = [n.name for n in nodes]
    if len(set(names)) != len(names):
        raise doc.error('nodes', f'node names must be unique: {names}')
    order = doc.data.get('shutdown_order') or []
    for i, name in enumerate(order):
        if name not in names:
            raise doc.error(f'shutdown_order.{i}', f"'{name}' is not a node of this profile")
    # Nodes not named in shutdown_order stop after the named ones, in reverse start order.
    order = list(order) + [n for n in reversed(names) if n not in order]
    cal_path, cal_values = calibration_overlay.load(doc.path, doc.data.get('calibration'))
    for n in nodes:
        if n.name == calibration_overlay.NODE:
            n.parameters.update(cal_values)         # measured on the day: over the profile's values
    return Profile(doc.path, str(doc.data.get('description', '')), nodes, order, _winch_block(doc), cal_path)
