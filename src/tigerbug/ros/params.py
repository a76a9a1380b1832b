"""Declared, described, validated ROS parameters.

    PARAMS = [
        Param('rate_hz', 50.0, 'control rate', min=1.0, max=200.0),
        Param('gait', 'tripod', 'gait', choices=gait_names()),
    ]
    self.params = ParameterSet(self, PARAMS, on_change=self._apply)
    self.params.rate_hz            # always a float, even after `-p rate_hz:=20`

A float parameter accepts an integer (users type `-p rate_hz:=20`). Values out of range or of the
wrong type are refused with a reason: at run time the set request fails with that reason; at
start-up the node logs an error and keeps the default instead of crashing -- or, with
``strict=True`` (a node that must not run on a value it was not given, e.g. the servo driver),
raises ParameterError, which the node's main turns into a one-line error and exit status 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from ..config import parameter_fields, parameter_spec


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: Sequence[str] | None = None
    read_only: bool = False
    validator: Callable[[Any], str | None] | None = None   # returns a reason to refuse, or None

    @property
    def kind(self) -> type:
        return type(self.default)

    def coerce(self, value: Any) -> Any:
        """The value as this parameter's type, or raise ValueError with a reason."""
        kind = self.kind
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{self.name} must be a number, got {value!r}')
            value = float(value)
            if not math.isfinite(value):
                raise ValueError(f'{self.name} must be finite, got {value}')
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f'{self.name} must be an integer, got {value!r}')
        elif kind is bool:
            if not isinstance(value, bool):
                raise ValueError(f'{self.name} must be true or false, got {value!r}')
        elif kind is str:
            if not isinstance(value, str):
                raise ValueError(f'{self.name} must be a string, got {value!r}')
        elif kind in (list, tuple):
            value = list(value)
        if self.min is not None and value < self.min:
            raise ValueError(f'{self.name} = {value} is below its minimum {self.min}')
        if self.max is not None and value > self.max:
            raise ValueError(f'{self.name} = {value} is above its maximum {self.max}')
        if self.choices is not None and value not in self.choices:
            raise ValueError(f"{self.name} = {value!r} is not one of {', '.join(self.choices)}")
        if self.validator is not None:
            reason = self.validator(value)
            if reason:
                raise ValueError(f'{self.name}: {reason}')
        return value

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description, read_only=self.read_only)
        constraints = []
        if self.kind is float:
            d.type = Parameter.Type.DOUBLE.value
            d.dynamic_typing = True          # so that an integer value is accepted, then coerced
            if self.min is not None or self.max is not None:
                constraints.append(f'[{self.min}, {self.max}]')
                d.floating_point_range = [FloatingPointRange(
                    from_value=float(self.min if self.min is not None else -1e300),
                    to_value=float(self.max if self.max is not None else 1e300))]
        elif self.kind is int and (self.min is not None or self.max is not None):
            d.integer_range = [IntegerRange(from_value=int(self.min if self.min is not None else -2**62),
                                            to_value=int(self.max if self.max is not None else 2**62),
                                            step=0)]
        if self.choices:
            constraints.append('one of: ' + ', '.join(self.choices))
        d.additional_constraints = '; '.join(constraints)
        return d


def params_of(cls: type, instance: Any = None) -> list[Param]:
    """One Param per ``tigerbug.config.parameter`` field of the dataclass ``cls`` (name, default,
    description, range from the field; the default from ``instance`` when given)."""
    out = []
    for f in parameter_fields(cls):
        name, default, spec = parameter_spec(f, instance)
        out.append(Param(name, default, spec['description'], min=spec['min'], max=spec['max'],
                         choices=spec['choices'], read_only=spec['read_only'], validator=spec['validator']))
    return out


def _one_line(exc: Exception) -> str:
    return ' '.join(str(exc).split())


class ParameterError(ValueError):
    """A start-up parameter value refused by a strict ParameterSet."""


_ALWAYS = ('use_sim_time', 'start_type_description_service')


def unknown_overrides(node, known) -> dict[str, str]:
    """Parameter values given to ``node`` (a parameter file, ``-p``) that it does not declare:
    name -> a hint ('; did you mean ...?' or ''). rclpy keeps such overrides without a word;
    a typo in a parameter file would otherwise be silently ignored."""
    import difflib
    # rclpy keeps every override given at start-up here (there is no public accessor)
    given = getattr(node, '_parameter_overrides', {}) or {}
    declared = set(known) | set(_ALWAYS)
    out = {}
    for name in sorted(given):
        if name in declared or name.startswith('qos_overrides.'):
            continue
        close = difflib.get_close_matches(name, sorted(known), n=1)
        out[name] = f'; did you mean {close[0]!r}?' if close else ''
    return out


class ParameterSet:
    """The node's declared parameters; attribute access gives the current (coerced) values."""

    def __init__(self, node, params: Sequence[Param],
                 on_change: Callable[[dict[str, Any]], str | None] | None = None, strict: bool = False,
                 also_known: Sequence[str] = (), check_unknown: bool = True):
        self._node = node
        self._params = {p.name: p for p in params}
        self._values: dict[str, Any] = {}
        self._on_change = on_change
        for p in params:
            try:
                declared = node.declare_parameter(p.name, p.default, p.descriptor())
            except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
                # rclpy refuses an override outside the descriptor's range or of the wrong type
                # by raising: log it and keep the default, as for values coerce() refuses.
                if strict:
                    raise ParameterError(_one_line(exc)) from None
                node.get_logger().error(f'{exc}; using the default {p.default!r}')
                declared = node.declare_parameter(p.name, p.default, p.descriptor(), ignore_override=True)
            try:
                self._values[p.name] = p.coerce(declared.value)
            except ValueError as exc:
                if strict:
                    raise ParameterError(str(exc)) from None
                node.get_logger().error(f'{exc}; using the default {p.default!r}')
                self._values[p.name] = p.default
        node.add_on_set_parameters_callback(self._on_set)
        # given names no parameter of the node has (``also_known``: a node's other ParameterSets;
        # ``check_unknown`` False: a set declared before the node's main one, which checks)
        self.unknown = unknown_overrides(node, [*self._params, *also_known]) if check_unknown else {}
        for name, hint in self.unknown.items():
            node.get_logger().warn(f'parameter {name!r} was given but {node.get_name()} has no such '
                                   f'parameter: ignored{hint}')

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__['_values'][name]
        except KeyError:
            raise AttributeError(name) from None

    def as_dict(self) -> dict[str, Any]:
        return dict(self._values)

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        changes: dict[str, Any] = {}
        for prm in parameters:
            spec = self._params.get(prm.name)
            if spec is None:
                continue
            if spec.read_only:
                return SetParametersResult(successful=False, reason=f'{prm.name} is read-only')
            try:
                changes[prm.name] = spec.coerce(prm.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        if self._on_change is not None and changes:
            reason = self._on_change({**self._values, **changes})
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        self._values.update(changes)
        return SetParametersResult(successful=True)
