"""One place per parameter (tigerbug.config): the config dataclasses' parameter fields carry
default, description and range, and the dataclass is built back from parameter values."""
from dataclasses import fields

from tigerbug.config import from_values, parameter_fields, parameter_spec
from tigerbug.controller import ControllerConfig
from tigerbug.gait.base import GaitParams


def test_parameter_fields_describe_themselves_and_round_trip():
    for cls in (ControllerConfig, GaitParams):
        specs = [parameter_spec(f) for f in parameter_fields(cls)]
        assert specs, cls
        for name, default, spec in specs:
            assert spec['description'] and isinstance(default, float), name
            assert spec['min'] is not None and spec['max'] is not None and spec['min'] <= default <= spec['max'], name
        values = {name: default * 1.01 for name, default, _ in specs}
        built = from_values(cls, values)
        assert all(getattr(built, n) == v for n, v in values.items())
        others = {f.name for f in fields(cls)} - set(values)
        assert all(getattr(built, n) == getattr(cls(), n) for n in others)     # the rest: defaults
    assert {f.name for f in parameter_fields(GaitParams)} == {'step_length', 'stride_length', 'swing_distance',
                                                              'foot_height', 'max_restrictedness', 'smoothing'}
