"""The runs of a sweep: a scenario, axes (`--grid KEY=VALUES`) and/or a cases file, each run a Case.

An axis is `key=a:b:step` (a to b inclusive) or `key=v1,v2,...`; a comma inside brackets belongs to the value
(`wind.noise_psd=[0.05,0.05,0.005],[0,0,0]` is two values). The grid is the product of the axes, the first axis
the slowest. A case's id is a hash of what makes its result: scenario name and text, overrides, duration and
warm-up cycles, so a row computed once is recognised by --resume (and a changed scenario file is not).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import yaml

from kite_sim.scenario import find_scenario


@dataclass(frozen=True)
class Case:
    index: int                          # position in this sweep (the table's row order)
    scenario: str                       # name or path, as load_scenario takes it
    scenario_sha256: str                # of the scenario file's text: the worker checks its own against it
    overrides: Tuple[str, ...]          # 'key=value', the fixed --set ones first, then the case's own
    axes: Tuple[Tuple[str, str], ...]   # (key, value text) of the case's own overrides: the table's axis columns
    duration_s: Optional[float] = None  # None: the scenario's duration_s
    skip_cycles: int = 1

    @property
    def case_id(self) -> str:
        key = [self.scenario, self.scenario_sha256, list(self.overrides), self.duration_s, self.skip_cycles]
        return hashlib.sha256(json.dumps(key).encode()).hexdigest()[:16]


def scenario_sha256(scenario: str) -> str:
    with open(find_scenario(scenario), 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()


def split_values(text: str) -> List[str]:
    """'a,b,[1,2]' -> ['a', 'b', '[1,2]']: commas at bracket depth 0 separate."""
    out, depth, cur = [], 0, ''
    for ch in text:
        depth += (ch in '[{') - (ch in ']}')
        if ch == ',' and depth == 0:
            out.append(cur.strip())
            cur = ''
        else:
            cur += ch
    out.append(cur.strip())
    if any(v == '' for v in out):
        raise ValueError(f'empty value in {text!r}')
    return out


def _number(v: float) -> str:
    r = round(v, 9)
    return str(int(r)) if float(r).is_integer() else repr(r)


def parse_axis(text: str) -> Tuple[str, List[str]]:
    """'wind.speed_mps=14:30:1' -> ('wind.speed_mps', ['14', '15', ..., '30']); 'k=a,b' -> ('k', ['a', 'b'])."""
    key, sep, values = text.partition('=')
    key = key.strip()
    if not sep or not key or not values.strip():
        raise ValueError(f'axis {text!r}: expected KEY=a:b:step or KEY=v1,v2,...')
    parts = values.split(':')
    if len(parts) == 3 and '[' not in values:
        try:
            a, b, step = (float(p) for p in parts)
        except ValueError:
            raise ValueError(f'axis {text!r}: a:b:step needs three numbers') from None
        if not step > 0 or b < a:
            raise ValueError(f'axis {text!r}: needs a <= b and step > 0')
        n = int(math.floor((b - a) / step + 1e-9)) + 1
        return key, [_number(a + i * step) for i in range(n)]
    return key, split_values(values)


def _value_text(v: Any) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, float):
        return _number(v)
    return yaml.safe_dump(v, default_flow_style=True, width=10 ** 6).strip().removesuffix('...').strip()


def load_cases_file(path: str) -> Tuple[Dict[str, Any], List[List[Tuple[str, str]]]]:
    """A cases file: a list of {key: value} mappings, or a mapping with `cases:` (that list) and optionally
    `scenario`, `duration_s`, `skip_cycles` and `set` (overrides for every case)."""
    doc = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    head = {} if isinstance(doc, list) else dict(doc or {})
    items = doc if isinstance(doc, list) else head.pop('cases', None)
    if not isinstance(items, list) or not all(isinstance(c, dict) for c in items):
        raise ValueError(f'{path}: expected a list of {{key: value}} mappings (or `cases:` holding one)')
    unknown = set(head) - {'scenario', 'duration_s', 'skip_cycles', 'set'}
    if unknown:
        raise ValueError(f'{path}: unknown keys {sorted(unknown)}; allowed: scenario, duration_s, skip_cycles, set, '
                         f'cases')
    return head, [[(str(k), _value_text(v)) for k, v in c.items()] for c in items]


def build_cases(scenario: str, grid: Sequence[str] = (), fixed: Sequence[str] = (),
                listed: Optional[List[List[Tuple[str, str]]]] = None, duration_s: Optional[float] = None,
                skip_cycles: int = 1) -> List[Case]:
    """Every run: the listed cases (or one empty case) times the grid's product, each with the fixed overrides."""
    sha = scenario_sha256(scenario)
    axes = [parse_axis(a) for a in grid]
    keys = [k for k, _ in axes]
    if len(set(keys)) != len(keys):
        raise ValueError(f'an axis is given twice: {keys}')
    grid_points = [list(zip(keys, vals, strict=True)) for vals in itertools.product(*(v for _, v in axes))]
    out = []
    for own in itertools.product(listed if listed else [[]], grid_points):
        pairs = tuple(own[0]) + tuple(own[1])
        over = tuple(fixed) + tuple(f'{k}={v}' for k, v in pairs)
        out.append(Case(len(out), scenario, sha, over, pairs, duration_s, skip_cycles))
    ids = [c.case_id for c in out]
    if len(set(ids)) != len(ids):
        raise ValueError('two cases are the same run (repeated values in an axis or the cases file)')
    return out
