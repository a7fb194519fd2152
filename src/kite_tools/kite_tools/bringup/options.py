"""`kite up` options applied to a loaded profile (plain Python): --record adds the recorder,
--console-port sets the console's port, --mode starts the demo cycle, --set overrides parameters
(--set winch.gear_ratio=2 sets the profile's winch block, for every node)."""
from __future__ import annotations

import copy
from typing import Iterable, Optional

import yaml

from kite_tools.bringup.profile import NodeSpec, Profile, winch_problem

MODES = ('auto', 'adaptive')
RECORDER = 'recorder'


class OptionError(ValueError):
    pass


def parse_set(item: str):
    """'node.param=value' -> (node, param, value), the value read as YAML (24 -> int, true -> bool)."""
    key, sep, text = item.partition('=')
    node, dot, param = key.partition('.')
    if not sep or not dot or not node or not param:
        raise OptionError(f"--set {item!r}: expected NODE.PARAMETER=VALUE, e.g. sim.wind_speed_mps=24")
    try:
        value = yaml.safe_load(text) if text else ''
    except yaml.YAMLError:
        value = text
    return node, param, value


def apply_options(profile: Profile, record_dir: Optional[str] = None, console_port: Optional[int] = None,
                  mode: Optional[str] = None, sets: Iterable[str] = ()) -> Profile:
    p = copy.deepcopy(profile)
    if record_dir:
        if not p.has(RECORDER):
            # first to start (it sees every topic appear), last to stop (it records the shutdown)
            p.nodes.insert(0, NodeSpec(RECORDER, 'kite_control', 'recorder', required=False))
        p.node(RECORDER).parameters['output_dir'] = record_dir
        p.shutdown_order = [n for n in p.shutdown_order if n != RECORDER] + [RECORDER]
    if console_port is not None:
        if not 0 <= console_port <= 65535:
            raise OptionError(f'--console-port {console_port}: must be 0..65535 (0: any free port)')
        if not p.has('console'):
            raise OptionError(f'--console-port: profile {p.path} has no console node')
        p.node('console').parameters['port'] = int(console_port)
    if mode:
        if mode not in MODES:
            raise OptionError(f"--mode {mode!r}: one of {', '.join(MODES)}")
        for name, param, value in (('sim', 'start_airborne', True), ('controller', 'start_mode', mode)):
            if p.has(name):
                p.node(name).parameters[param] = value
        if not p.has('controller'):
            raise OptionError(f'--mode: profile {p.path} has no controller node')
    for item in sets:
        node, param, value = parse_set(item)
        if node == 'winch' and not p.has('winch'):     # the profile's winch block: every node's winch.*
            why = winch_problem(param, value)
            if why:
                raise OptionError(f'--set {item!r}: winch.{param}: {why}')
            p.winch[param] = value
            continue
        if not p.has(node):
            raise OptionError(f"--set {item!r}: no node '{node}' in the profile; "
                              f"nodes: {', '.join(n.name for n in p.nodes)}")
        p.node(node).parameters[param] = value
    return p


def console_url(profile: Profile, default_port: int = 8080) -> Optional[str]:
    if not profile.has('console'):
        return None
    port = profile.node('console').parameters.get('port', default_port)
    if port == 0:
        return 'http://localhost:<free port> (port 0: see the console\'s /diagnostics)'
    return f"http://localhost:{port}/"
