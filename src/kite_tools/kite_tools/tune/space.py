"""What `kite tune` searches: ADAPTIVE's set-points (the controller's own parameter names, docs/controller.md),
each within a range inside the parameter's own, around today's defaults. Every name is one of control/settings.py's
(tests/tools/test_sweep_core.py checks); one the controller loses later is left out of the default space.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Dict, List, Mapping, Sequence

from kite_control.control.settings import ControllerSettings, flatten, param_specs

DEG = math.pi / 180.0


@dataclass(frozen=True)
class Knob:
    name: str            # controller parameter, group.field
    lo: float
    hi: float
    why: str = ''


SPACE = (
    Knob('adaptive.tension_per_speed2', 2.0, 16.0, 'reel-out law T = c v^2 (Loyd: one c for every wind)'),
    Knob('adaptive.pitch_deploy_rad', 10 * DEG, 30 * DEG, 'reel-out pitch'),
    Knob('adaptive.reel_in_speed_mps', 2.5, 6.0, 'reel-in speed target'),
    Knob('adaptive.reel_in_current_max_a', 5.0, 20.0, 'highest reel-in current'),
    Knob('adaptive.pitch_retrieve_rad', -6 * DEG, 8 * DEG, 'first reel-in pitch (then trimmed)'),
    Knob('adaptive.retrieve_tension_n', 6.0, 40.0, 'reel-in tension target of the pitch trim'),
    Knob('adaptive.pitch_trim_rad_per_n_s', 0.0005, 0.01, 'reel-in pitch trim gain'),
    Knob('adaptive.pitch_rate_rad_per_s', 0.05, 0.4, 'pitch set-point slew rate'),
    Knob('adaptive.min_airspeed_mps', 16.0, 23.0, 'airspeed guard'),
    Knob('envelope.tension_high_n', 60.0, 150.0, 'above this tension the envelope lowers the pitch'),
    Knob('adaptive.cable_max_m', 160.0, 400.0, 'relay: reel-in at this length'),
    Knob('cycle.cable_min_m', 60.0, 120.0, 'relay: reel-out at this length'),
    Knob('spoiler.fraction', 0.0, 0.8, 'reel-in spoiler'),
)


def knobs(names: Sequence[str] = ()) -> List[Knob]:
    """The search space (the knobs this controller has), or the named part of it; a name outside it is refused."""
    known = {s.name for s in param_specs()}
    by = {k.name: k for k in SPACE if k.name in known}
    if not names:
        return list(by.values())
    bad = [n for n in names if n not in by]
    if bad:
        raise ValueError(f'not a tunable set-point: {bad}; tunable: {", ".join(by)}')
    return [by[n] for n in names]


def check_space(space: Sequence[Knob]) -> None:
    """Every range within its parameter's own range (the settings would refuse the value otherwise)."""
    specs = {s.name: s for s in param_specs()}
    for k in space:
        s = specs[k.name]
        if not (s.min <= k.lo < k.hi <= s.max):
            raise ValueError(f'{k.name}: search range {k.lo:g}..{k.hi:g} outside the parameter\'s '
                             f'{s.min:g}..{s.max:g}')


def defaults(space: Sequence[Knob], base: ControllerSettings = ControllerSettings()) -> Dict[str, float]:
    """Today's values of the knobs (the study's first trial: the incumbent), clipped into the search range."""
    flat = flatten(base)
    return {k.name: min(k.hi, max(k.lo, float(flat[k.name]))) for k in space}


def suggest(trial, space: Sequence[Knob]) -> Dict[str, float]:
    return {k.name: trial.suggest_float(k.name, k.lo, k.hi) for k in space}


def overrides(values: Mapping[str, float]) -> List[str]:
    """Scenario overrides (kite sim --set) for these set-points."""
    return [f'controller.{name}={float(v)!r}' for name, v in values.items()]
