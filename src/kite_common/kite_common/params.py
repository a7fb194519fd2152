"""Parameter specifications with units and ranges, and their checks (plain Python, no rclpy).

Every node declares its parameters from a list of ParamSpec; a value out of range or of the wrong
type is refused with a message naming the parameter, the value and what is allowed.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from typing import Any, List, Mapping, Optional, Sequence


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


def setting(default: Any, description: str, lo: Optional[float] = None, hi: Optional[float] = None,
            choices: Optional[Sequence[str]] = None, read_only: bool = False):
    """A settings-dataclass field that is also a parameter: its ParamSpec comes from specs_from_dataclass."""
    return field(default=default, metadata={'description': description, 'min': lo, 'max': hi,
                                            'choices': choices, 'read_only': read_only})


def specs_from_dataclass(cls, prefix: str = '') -> List[ParamSpec]:
    """The ParamSpecs of a settings dataclass, named as its fields; a field holding a nested settings
    dataclass gives its own fields under 'field.' (the nested parameter YAML of ros2_controllers)."""
    specs = []
    for f in fields(cls):
        if f.default is MISSING and f.default_factory is not MISSING and is_dataclass(_field_default(f)):
            specs += specs_from_dataclass(_field_default(f).__class__, f'{prefix}{f.name}.')
            continue
        md = f.metadata
        specs.append(ParamSpec(prefix + f.name, f.default, md.get('description', ''), md.get('min'), md.get('max'),
                               md.get('choices'), bool(md.get('read_only', False))))
    return specs


def dataclass_from_values(cls, values: Mapping[str, Any], prefix: str = ''):
    """An instance of a settings dataclass from parameter values named as specs_from_dataclass names them
    (missing names keep their defaults)."""
    kwargs = {}
    for f in fields(cls):
        default = _field_default(f)
        if is_dataclass(default) and f.default is MISSING:
            kwargs[f.name] = dataclass_from_values(default.__class__, values, f'{prefix}{f.name}.')
        elif prefix + f.name in values:
            v = values[prefix + f.name]
            kwargs[f.name] = float(v) if isinstance(default, float) and isinstance(v, int) else v
    return cls(**kwargs)


def _field_default(f):
    return f.default_factory() if f.default is MISSING else f.default
