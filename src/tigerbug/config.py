"""Configuration fields that are also node parameters: one place for each parameter.

A config dataclass declares a parameter with ``parameter(default, description, min=, max=)``
(a dataclass field whose metadata holds the description and the range); the ROS glue
(``tigerbug.ros.params.params_of``) turns those fields into declared, described, validated ROS
parameters of the same names, and ``from_values`` builds the dataclass back from the node's
parameter values. So a parameter is written once: field, default, description, range.
"""
from __future__ import annotations

from dataclasses import MISSING, Field, field, fields
from typing import Any

PARAMETER = 'parameter'


def parameter(default: Any, description: str, *, min: float | None = None, max: float | None = None,
              choices: tuple[str, ...] | None = None, read_only: bool = False) -> Any:
    """A dataclass field that is a node parameter of the same name."""
    return field(default=default, metadata={PARAMETER: dict(description=description, min=min, max=max,
                                                            choices=choices, read_only=read_only)})


def parameter_fields(cls: type) -> list[Field]:
    """The fields of dataclass ``cls`` declared with ``parameter``, in order."""
    return [f for f in fields(cls) if PARAMETER in f.metadata]


def parameter_spec(f: Field, instance: Any = None) -> tuple[str, Any, dict[str, Any]]:
    """(name, default, {description, min, max, choices, read_only}) of a parameter field; the
    default from ``instance`` when given."""
    default = getattr(instance, f.name) if instance is not None else f.default
    if default is MISSING:
        raise ValueError(f'parameter {f.name} needs a default')
    return f.name, default, dict(f.metadata[PARAMETER])


def from_values(cls: type, values: dict[str, Any], **others: Any) -> Any:
    """``cls`` with its parameter fields from ``values`` (by name) and the rest from ``others``
    (or their defaults)."""
    return cls(**{f.name: values[f.name] for f in parameter_fields(cls) if f.name in values}, **others)


__all__ = ['PARAMETER', 'from_values', 'parameter', 'parameter_fields', 'parameter_spec']
