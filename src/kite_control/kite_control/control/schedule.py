"""A gain schedule: controller set-points against the wind, linearly interpolated by the wind estimate.

The file (written by `kite tune`, docs/sweep.md) is YAML:

    mode: adaptive                  # the cycle the set-points were tuned for
    points:                         # ascending wind; every point sets the same parameters
      - wind_mps: 22.0
        set: {adaptive.tension_per_speed2: 7.9, adaptive.reel_in_speed_mps: 4.6, ...}
      - wind_mps: 25.0
        set: {...}
    about: {...}                    # provenance (scenario, trials, seeds, figures), not read here

Parameter names are the controller's (`group.field`, docs/controller.md, Parameters). Between two points each
value is interpolated linearly in the wind; outside the first and last point the end values hold. Every point
is checked against ControllerSettings (names, ranges and the relations between fields) when loaded; linear
interpolation between two valid points keeps every linear relation (cable_min_m < cable_max_m, ...) valid.
The controller node loads one by its `gain_schedule_file` parameter; ScheduleFollower applies it at every phase
change (reel-out, reel-in) from ADAPTIVE's wind estimate, so a law's loops are not rebuilt within a phase.
Plain Python: no rclpy, no simulator.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Tuple

import yaml

from kite_control.control.settings import ControllerSettings


class ScheduleError(ValueError):
    pass


@dataclass(frozen=True)
class GainSchedule:
    winds_mps: Tuple[float, ...]
    values: Mapping[str, Tuple[float, ...]]       # parameter name -> its value at each wind
    mode: str = 'adaptive'

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(self.values)

    def at(self, wind_mps: float) -> Dict[str, float]:
        """The set-points for this wind: interpolated between the points around it, the end values outside."""
        w = self.winds_mps
        if not math.isfinite(wind_mps) or wind_mps <= w[0]:
            return {k: v[0] for k, v in self.values.items()}
        if wind_mps >= w[-1]:
            return {k: v[-1] for k, v in self.values.items()}
        j = bisect.bisect_right(w, wind_mps)
        f = (wind_mps - w[j - 1]) / (w[j] - w[j - 1])
        return {k: v[j - 1] + f * (v[j] - v[j - 1]) for k, v in self.values.items()}

    def settings_at(self, wind_mps: float, base: ControllerSettings) -> ControllerSettings:
        """`base` with this wind's set-points (ValueError if they break a relation with base's other fields)."""
        return base.with_values(self.at(wind_mps))

    def to_mapping(self, about: Mapping[str, Any] = ()) -> Dict[str, Any]:
        points = [{'wind_mps': w, 'set': {k: v[i] for k, v in self.values.items()}}
                  for i, w in enumerate(self.winds_mps)]
        return {'mode': self.mode, 'points': points, **({'about': dict(about)} if about else {})}


def _number(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise ScheduleError(f'{where}: {v!r} is not a finite number')
    return float(v)


def from_mapping(doc: Mapping[str, Any], where: str = 'schedule') -> GainSchedule:
    """A GainSchedule from the file's mapping; ScheduleError naming the point and key when it is malformed."""
    points = doc.get('points') if isinstance(doc, Mapping) else None
    if not isinstance(points, list) or not points:
        raise ScheduleError(f'{where}: needs `points:`, a list of {{wind_mps, set}}')
    winds, sets = [], []
    for i, p in enumerate(points):
        if not isinstance(p, Mapping) or not isinstance(p.get('set'), Mapping) or not p['set']:
            raise ScheduleError(f'{where}: point {i} needs wind_mps and a non-empty `set:` mapping')
        winds.append(_number(f'{where}: point {i} wind_mps', p.get('wind_mps')))
        sets.append({str(k): _number(f'{where}: point {i} {k}', v) for k, v in p['set'].items()})
    if any(b <= a for a, b in zip(winds, winds[1:], strict=False)):
        raise ScheduleError(f'{where}: wind_mps must ascend strictly, got {winds}')
    names = list(sets[0])
    for i, s in enumerate(sets):
        if set(s) != set(names):
            raise ScheduleError(f'{where}: point {i} sets {sorted(s)}, point 0 sets {sorted(names)}: every point '
                                f'must set the same parameters')
        try:
            ControllerSettings().with_values(s)
        except ValueError as exc:
            raise ScheduleError(f'{where}: point {i} (wind {winds[i]:g} m/s): {exc}') from None
    mode = str(doc.get('mode', 'adaptive'))
    return GainSchedule(tuple(winds), {k: tuple(s[k] for s in sets) for k in names}, mode)


def load(path: str) -> GainSchedule:
    try:
        with open(path, encoding='utf-8') as f:
            doc = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise ScheduleError(f'{path}: {exc}') from None
    return from_mapping(doc, path)


def dump(schedule: GainSchedule, path: str, about: Mapping[str, Any] = (), header: str = '') -> None:
    text = yaml.safe_dump(schedule.to_mapping(about), sort_keys=False, default_flow_style=False)
    with open(path, 'w', encoding='utf-8') as f:
        f.write(''.join(f'# {line}\n' for line in header.splitlines()) + text)


class ScheduleFollower:
    """Applies a schedule to a PhaseMachine: at each phase change of a cycle, `base` with the set-points of the
    wind estimate then (ADAPTIVE's low-passed one); the settings are rebuilt only when a value moved."""

    def __init__(self, schedule: GainSchedule, base: ControllerSettings):
        self.schedule, self.base = schedule, base
        self.applied: Optional[Dict[str, float]] = None
        self.wind_mps = math.nan            # the wind estimate the applied values are for
        self.problem = ''                   # why the last application was refused ('' when it was not)
        self._phase: Optional[int] = None

    def set_base(self, pm, base: ControllerSettings) -> None:
        """The operator's settings changed: they are the base from now on, the schedule reapplied on them."""
        self.base, self.applied = base, None
        self.apply(pm)

    def update(self, pm) -> bool:
        """After a control step: True when the settings were changed (only ever at a phase change)."""
        if pm.phase == self._phase:
            return False
        self._phase = pm.phase
        return self.apply(pm)

    def apply(self, pm) -> bool:
        wind = pm.adaptive.wind.wind_mps
        values = self.schedule.at(wind)
        if values == self.applied:
            return False
        try:
            pm.set_settings(self.base.with_values(values))
        except ValueError as exc:          # a relation with the base's other fields: keep flying what is set
            self.problem = str(exc)
            return False
        self.applied, self.wind_mps, self.problem = values, wind, ''
        return True
