"""Parameter specifications with units and ranges, and their checks (plain Python, no rclpy).

Every node declares its parameters from a list of ParamSpec; a value out of range or of the wrong
type is refused with a message naming the parameter, the value and what is allowed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Sequence


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    description: str
    min: Optional[float] = None
    max: Optional[float] = None
    choices: Optional[Sequence[str]] = None
    read_only: bool = False

    @property
    def kind(self) -> type:
        return type(self.default)

    def allowed(self) -> str:
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.min is not None or self.max is not None:
            lo = '-inf' if self.min is None else f'{self.min:g}'
            hi = 'inf' if self.max is None else f'{self.max:g}'
            return f'[{lo}, {hi}]'
        return f'any {self.kind.__name__}'


def check(spec: ParamSpec, value: Any) -> Optional[str]:
    """Return None if value is acceptable for spec, else the reason it is refused."""
    kind = spec.kind
    ok_type = isinstance(value, kind) and not (kind is not bool and isinstance(value, bool))
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        ok_type, value = True, float(value)
    if not ok_type:
        return (f"parameter '{spec.name}' = {value!r} has type {type(value).__name__}, "
                f'expected {kind.__name__} {spec.allowed()}')
    if spec.choices is not None and value not in spec.choices:
        return f"parameter '{spec.name}' = {value!r} is not allowed: {spec.allowed()}"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if value != value:  # NaN
            return f"parameter '{spec.name}' = nan is not a number: allowed {spec.allowed()}"
        if (spec.min is not None and value < spec.min) or (spec.max is not None and value > spec.max):
            return f"parameter '{spec.name}' = {value!r} is out of range: allowed {spec.allowed()}"
    return None


def find(specs: Sequence[ParamSpec], name: str) -> Optional[ParamSpec]:
    return next((s for s in specs if s.name == name), None)
