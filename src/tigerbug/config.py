"""Configuration fields that are also node parameters: one place for each parameter.

A config dataclass declares a parameter with ``parameter(default, description, min=, max=)``
(a dataclass field whose metadata holds the description and the range); the ROS glue
(``tigerbug.ros.params.params_of``) turns those fields into declared, described, validated ROS
parameters, and ``from_values`` builds the dataclass back from the node's parameter values. So a
parameter is written once: field, default, description, range. The ROS parameter has the field's
name unless ``name=`` gives another (e.g. a core field ``sit_time_s`` that the node calls
``sit_time``); ``validator`` is a function of the value returning a reason to refuse it, or None.

The core's configurations (ControllerConfig, GaitParams, PostureParams, DriverConfig, ...) and
each node's own parameters (a dataclass in the node's module) are declared this way.
"""
from __future__ import annotations

from dataclasses import MISSING, Field, field, fields
from typing import Any, Callable

PARAMETER = 'parameter'


def parameter(default: Any, description: str, *, min: float | None = None, max: float | None = None,
              choices: tuple[str, ...] | None = None, read_only: bool = False, name: str | None = None,
              validator: Callable[[Any], str | None] | None = None) -> Any:
    """A dataclass field that is a node parameter (of the field's name, or ``name``)."""
    return field(default=default, metadata={PARAMETER: dict(description=description, min=min, max=max,
                                                            choices=choices, read_only=read_only,
                                                            name=name, validator=validator)})


def parameter_fields(cls: type) -> list[Field]:
    """The fields of dataclass ``cls`` declared with ``parameter``, in order."""
    return [f for f in fields(cls) if PARAMETER in f.metadata]


def parameter_name(f: Field) -> str:
    """The ROS parameter name of a parameter field."""
    return f.metadata[PARAMETER]['name'] or f.name


def parameter_spec(f: Field, instance: Any = None) -> tuple[str, Any, dict[str, Any]]:
    """(parameter name, default, {description, min, max, choices, read_only, validator}) of a
    parameter field; the default from ``instance`` when given."""
    default = getattr(instance, f.name) if instance is not None else f.default
    if default is MISSING:
        raise ValueError(f'parameter {f.name} needs a default')
    spec = dict(f.metadata[PARAMETER])
    del spec['name']
    return parameter_name(f), default, spec


def from_values(cls: type, values: dict[str, Any], **others: Any) -> Any:
    """``cls`` with its parameter fields from ``values`` (by parameter name) and the rest from
    ``others`` (or their defaults)."""
    return cls(**{f.name: values[parameter_name(f)] for f in parameter_fields(cls)
                  if parameter_name(f) in values}, **others)


__all__ = ['PARAMETER', 'from_values', 'parameter', 'parameter_fields', 'parameter_name', 'parameter_spec']
