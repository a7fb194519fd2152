"""Declare ParamSpecs on an rclpy node, with descriptors the console reads, and refuse bad values.

A bad override at start-up is logged and replaced by the default (the node keeps running); a bad
value set at run time is refused through the set-parameters result, with the reason.
"""
from __future__ import annotations

from typing import Callable, Dict, Optional, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from kite_common.params import ParamSpec, check, find


def _descriptor(spec: ParamSpec) -> ParameterDescriptor:
    # dynamic typing: a value of the wrong type reaches our check, whose refusal names the parameter
    # (rclpy's own type error does not)
    d = ParameterDescriptor(description=spec.description, read_only=spec.read_only, dynamic_typing=True)
    if spec.choices is not None:
        d.additional_constraints = 'one of: ' + ', '.join(spec.choices)
    elif spec.kind is float and spec.min is not None and spec.max is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.min), to_value=float(spec.max))]
    elif spec.kind is int and spec.min is not None and spec.max is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max))]
    return d


class ParamTable:
    """Current values of a node's parameters, kept in step with the node's parameter server."""

    def __init__(self, node: Node, specs: Sequence[ParamSpec],
                 on_change: Optional[Callable[[Dict[str, object]], None]] = None):
        self._node = node
        self._specs = list(specs)
        self.values: Dict[str, object] = {}
        self._on_change = on_change
        for spec in self._specs:
            self.values[spec.name] = self._declare(spec)
        node.add_on_set_parameters_callback(self._on_set)

    def __getitem__(self, name: str):
        return self.values[name]

    def _declare(self, spec: ParamSpec):
        log = self._node.get_logger()
        try:
            value = self._node.declare_parameter(spec.name, spec.default, _descriptor(spec)).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            log.error(f"refused start-up value of '{spec.name}': {exc}; using default {spec.default!r}")
            return self._node.declare_parameter(spec.name, spec.default, _descriptor(spec),
                                                ignore_override=True).value
        reason = check(spec, value)
        if reason:
            log.error(f'refused start-up value: {reason}; using default {spec.default!r}')
            self._node.set_parameters([Parameter(spec.name, value=spec.default)])
            return spec.default
        return float(value) if spec.kind is float else value

    def _on_set(self, params) -> SetParametersResult:
        changed = {}
        for p in params:
            spec = find(self._specs, p.name)
            if spec is None:
                continue
            reason = check(spec, p.value)
            if reason:
                self._node.get_logger().warning(f'refused: {reason}')
                return SetParametersResult(successful=False, reason=reason)
            changed[p.name] = float(p.value) if spec.kind is float else p.value
        self.values.update(changed)
        if changed and self._on_change:
            self._on_change(changed)
        return SetParametersResult(successful=True)
