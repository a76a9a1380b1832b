"""One place per parameter (tigerbug.config): the config dataclasses' parameter fields carry
default, description and range, and the dataclass is built back from parameter values."""
from dataclasses import fields

import pytest

from tigerbug.config import from_values, parameter, parameter_fields, parameter_spec
from tigerbug.controller import ControllerConfig
from tigerbug.gait.base import GaitParams
from tigerbug.odometry import OdometryNoise
from tigerbug.posture import PostureParams
from tigerbug.ssc32.driver import DriverConfig


def test_parameter_fields_describe_themselves_and_round_trip():
    for cls in (ControllerConfig, GaitParams):
        specs = [parameter_spec(f) for f in parameter_fields(cls)]
        assert specs, cls
        for name, default, spec in specs:
            assert spec['description'] and isinstance(default, (float, bool, int, str)), name
            if isinstance(default, bool):           # a switch: no range
                continue
            if isinstance(default, str):            # a choice
                assert spec['choices'] and default in spec['choices'], name
                continue
            assert spec['min'] is not None and spec['max'] is not None and spec['min'] <= default <= spec['max'], name

        def other(default, spec):
            if isinstance(default, bool):
                return not default
            if isinstance(default, str):
                return next(c for c in spec['choices'] if c != default)
            return default + 1 if isinstance(default, int) else default * 1.01
        values = {name: other(default, spec) for name, default, spec in specs}
        built = from_values(cls, values)
        assert all(getattr(built, n) == v for n, v in values.items())
        others = {f.name for f in fields(cls)} - set(values)
        assert all(getattr(built, n) == getattr(cls(), n) for n in others)     # the rest: defaults
    assert {f.name for f in parameter_fields(GaitParams)} == {'step_length', 'stride_length', 'swing_distance',
                                                              'foot_height', 'max_restrictedness', 'smoothing',
                                                              'search_depth', 'foothold_retries', 'search_wait',
                                                              'contact_overshoot'}


def test_a_parameter_may_have_another_name_and_a_validator():
    from dataclasses import dataclass

    from tigerbug.ros.params import params_of

    @dataclass
    class Settings:
        sit_time_s: float = parameter(1.5, 'how long sitting down takes', min=0.0, max=10.0, name='sit_time')
        gait: str = parameter('tripod', 'the gait', validator=lambda v: None if v in ('tripod', 'wave') else 'unknown')
        internal: int = 3

    name, default, spec = parameter_spec(parameter_fields(Settings)[0])
    assert (name, default) == ('sit_time', 1.5) and 'name' not in spec
    built = from_values(Settings, {'sit_time': 2.0, 'sit_time_s': 9.0, 'gait': 'wave', 'internal': 7})
    assert (built.sit_time_s, built.gait, built.internal) == (2.0, 'wave', 3)   # by parameter name only
    sit, gait = params_of(Settings)
    assert sit.name == 'sit_time' and sit.coerce(2) == 2.0 and isinstance(sit.coerce(2), float)  # ints accepted
    with pytest.raises(ValueError, match='above its maximum'):
        sit.coerce(11)
    assert gait.coerce('wave') == 'wave'
    with pytest.raises(ValueError, match='gait: unknown'):
        gait.coerce('gallop')


@pytest.mark.parametrize('cls', [ControllerConfig, GaitParams, PostureParams, DriverConfig, OdometryNoise])
def test_the_core_configs_round_trip_through_their_parameters(cls):
    from tigerbug.ros.params import params_of

    params = params_of(cls)
    assert params and len({p.name for p in params}) == len(params)
    assert from_values(cls, {p.name: p.coerce(p.default) for p in params}) == cls()
    for p in params:
        assert p.description and (p.min is None or p.min <= p.default) and (p.max is None or p.default <= p.max)
