"""A remote node's parameters as the console shows and edits them (plain Python, no rclpy).

The names, ranges and descriptions come from the node's own rcl_interfaces descriptors
(DescribeParameters), so the console knows nothing about the controller's parameter names: it
shows the writable numeric ones, and checks a value against the descriptor before sending it
(the node checks again and may refuse with its own reason).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Optional, Tuple

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

from kite_control.console.units import split_unit

NUMERIC = (ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE)
_TYPE_NAMES = {ParameterType.PARAMETER_BOOL: 'bool', ParameterType.PARAMETER_INTEGER: 'int',
               ParameterType.PARAMETER_DOUBLE: 'float', ParameterType.PARAMETER_STRING: 'string'}


@dataclass
class ParamInfo:
    name: str
    type: int                      # rcl_interfaces ParameterType
    value: Any = None
    min: Optional[float] = None
    max: Optional[float] = None
    step: float = 0.0              # 0: any value in the range
    description: str = ''
    read_only: bool = False

    @property
    def label(self) -> str:
        return split_unit(self.name)[0]

    @property
    def unit(self) -> str:
        return split_unit(self.name)[1]

    def allowed(self) -> str:
        if self.min is None and self.max is None:
            return f'any {_TYPE_NAMES.get(self.type, "value")}'
        lo = '-inf' if self.min is None else f'{self.min:g}'
        hi = 'inf' if self.max is None else f'{self.max:g}'
        unit = f' {self.unit}' if self.unit else ''
        step = f' in steps of {self.step:g}' if self.step else ''
        return f'[{lo}, {hi}]{unit}{step}'

    def to_json(self) -> Dict[str, Any]:
        return {'name': self.name, 'label': self.label, 'unit': self.unit,
                'type': _TYPE_NAMES.get(self.type, 'other'), 'value': json_number(self.value),
                'min': self.min, 'max': self.max, 'step': self.step, 'description': self.description,
                'read_only': self.read_only, 'allowed': self.allowed()}


def json_number(v):
    """NaN and infinities are not JSON: send null."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def value_from_msg(pv: ParameterValue) -> Any:
    t = pv.type
    if t == ParameterType.PARAMETER_BOOL:
        return pv.bool_value
    if t == ParameterType.PARAMETER_INTEGER:
        return pv.integer_value
    if t == ParameterType.PARAMETER_DOUBLE:
        return pv.double_value
    if t == ParameterType.PARAMETER_STRING:
        return pv.string_value
    return None


def value_to_msg(info: ParamInfo, value: Any) -> ParameterValue:
    if info.type == ParameterType.PARAMETER_INTEGER:
        return ParameterValue(type=info.type, integer_value=int(value))
    return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))


def parameter_msg(info: ParamInfo, value: Any) -> Parameter:
    return Parameter(name=info.name, value=value_to_msg(info, value))


def info_from_descriptor(desc, value: Any) -> ParamInfo:
    """desc: rcl_interfaces/ParameterDescriptor (or anything with its fields)."""
    lo = hi = None
    step = 0.0
    if desc.floating_point_range:
        r = desc.floating_point_range[0]
        lo, hi, step = float(r.from_value), float(r.to_value), float(r.step)
    elif desc.integer_range:
        r = desc.integer_range[0]
        lo, hi, step = float(r.from_value), float(r.to_value), float(r.step)
    t = desc.type if desc.type else (ParameterType.PARAMETER_DOUBLE if isinstance(value, float) else 0)
    return ParamInfo(name=desc.name, type=t, value=value, min=lo, max=hi, step=step,
                     description=desc.description, read_only=bool(desc.read_only))


def select_setpoints(infos: Iterable[ParamInfo], pattern: str) -> List[ParamInfo]:
    """The writable numeric parameters whose name matches pattern, in the node's own order; all of
    them if the pattern is empty or matches none (a renamed parameter must not vanish from the page)."""
    numeric = [i for i in infos if i.type in NUMERIC and not i.read_only and i.name != 'use_sim_time']
    rx = re.compile(pattern) if pattern else None
    chosen = [i for i in numeric if rx is None or rx.search(i.name)]
    return chosen or numeric


def check_value(info: ParamInfo, raw: Any) -> Tuple[Optional[Any], Optional[str]]:
    """(value, None) if raw is acceptable for info, else (None, reason naming parameter, value, range)."""
    unit = f' {info.unit}' if info.unit else ''
    if info.read_only:
        return None, f"parameter '{info.name}' is read-only"
    if info.type not in NUMERIC:
        return None, f"parameter '{info.name}' is not numeric; the console edits numbers only"
    if isinstance(raw, bool):
        return None, f"parameter '{info.name}' = {raw!r} is not a number"
    if isinstance(raw, str):
        text = raw.strip()
        try:
            value = int(text) if info.type == ParameterType.PARAMETER_INTEGER else float(text)
        except ValueError:
            return None, f"parameter '{info.name}' = {raw!r} is not a number: allowed {info.allowed()}"
    elif isinstance(raw, (int, float)):
        value = raw
    else:
        return None, f"parameter '{info.name}' = {raw!r} is not a number: allowed {info.allowed()}"
    if isinstance(value, float) and not math.isfinite(value):
        return None, f"parameter '{info.name}' = {value} is not a finite number: allowed {info.allowed()}"
    if info.type == ParameterType.PARAMETER_INTEGER:
        if isinstance(value, float):
            if not value.is_integer():
                return None, f"parameter '{info.name}' = {value:g} is not a whole number: allowed {info.allowed()}"
            value = int(value)
    else:
        value = float(value)
    if (info.min is not None and value < info.min) or (info.max is not None and value > info.max):
        return None, (f"parameter '{info.name}' = {value:g}{unit} is out of range: "
                      f'allowed {info.allowed()}')
    if info.step and info.min is not None:
        k = (value - info.min) / info.step
        if abs(k - round(k)) > 1e-6:
            return None, f"parameter '{info.name}' = {value:g}{unit} is not on the step: allowed {info.allowed()}"
    return value, None
