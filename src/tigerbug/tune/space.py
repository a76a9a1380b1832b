"""What `tigerbug tune` searches: gait_controller parameters, their bounds, and the reference sets.

A *point* is a plain dict ``{parameter name: value}`` whose names are the gait_controller's ROS
parameters (so the best point is written to a parameter file as it is). The optimiser searches
the unit box, one coordinate in [0, 1] per dimension (its nevergrad parametrization); a
``SearchSpace`` turns unit coordinates into points (``point_at``: over the bounds, on a log scale
where searched so, a choice per equal bin) and back (``unit_coordinates``, also the swarm's
spread), and points into the core's ``ControllerConfig`` (for a run, and to validate a point
exactly as the node will).

Spaces (thesis 5.3.2 swept the first three free-gait dimensions by hand, Table 3):

    free    max_restrictedness, step_length ("differential leg motion", m per algorithm cycle),
            swing_distance, foot_height, smoothing (Eq. 12), and the free gait's rule switches
            free.near_band, free.priority, free.swing_pace, free.yield_to_restricted, free.stagger,
            free.start_in_step, free.follow_landing
    fixed   gait (the duty factor: tripod 1/2, ripple 2/3, wave 5/6), step_length, stride_length,
            min_swing_time (the fastest swing), foot_height
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from ..controller import ControllerConfig, validate_config
from ..gait.base import GaitParams

_GAIT_FIELDS = frozenset(GaitParams.__dataclass_fields__)
#: gait_controller's prefix of the free gait's rule switches (``free.<FreeRules field>``)
RULE_PREFIX = 'free.'
_CONFIG_FIELDS = frozenset(ControllerConfig.__dataclass_fields__) - {'gait_params'}


@dataclass(frozen=True)
class Dimension:
    """One searched parameter (a gait_controller parameter of the same name)."""
    name: str
    lower: float = 0.0
    upper: float = 1.0
    unit: str = ''
    log: bool = False                       # searched on a log scale
    choices: tuple[Any, ...] = ()           # categorical when given (strings, or True/False)
    description: str = ''

    @property
    def categorical(self) -> bool:
        return bool(self.choices)

    def at(self, u: float) -> Any:
        """The value at unit coordinate ``u`` (clipped to [0, 1]): over the bounds (log scale if
        searched so), or the choice of the ``len(choices)`` equal bins ``u`` falls in. The inverse
        of ``unit_coordinate`` (a choice's coordinate lies in its own bin)."""
        u = min(1.0, max(0.0, float(u)))
        if self.categorical:
            n = len(self.choices)
            return self.choices[min(int(u * n), n - 1)]
        if u == 1.0:                        # the bound itself (exp(log(upper)) need not be upper)
            return self.upper
        if self.log:
            v = math.exp(math.log(self.lower) + u * (math.log(self.upper) - math.log(self.lower)))
        else:
            v = self.lower + u * (self.upper - self.lower)
        return min(self.upper, max(self.lower, v))

    def unit_coordinate(self, value: Any) -> float:
        """``value`` mapped to [0, 1] over the bounds (log scale if searched so; a choice's index)."""
        if self.categorical:
            n = len(self.choices)
            return self.choices.index(value) / (n - 1) if n > 1 else 0.0
        if self.log:
            return (math.log(value) - math.log(self.lower)) / (math.log(self.upper) - math.log(self.lower))
        return (float(value) - self.lower) / (self.upper - self.lower)

    def check(self, value: Any) -> Any:
        """``value`` as this dimension's type within its bounds, else ValueError."""
        if self.categorical:
            if not any(value == c and type(value) is type(c) for c in self.choices):
                raise ValueError(f'{self.name} = {value!r} is not one of {", ".join(map(str, self.choices))}')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f'{self.name} must be a finite number, got {value!r}')
        if not self.lower <= value <= self.upper:
            raise ValueError(f'{self.name} = {value} is outside [{self.lower}, {self.upper}]')
        return float(value)

    def describe(self) -> str:
        if self.categorical:
            return f'{self.name} in {{{", ".join(str(c).lower() if isinstance(c, bool) else str(c) for c in self.choices)}}}'
        scale = ' (log)' if self.log else ''
        return f'{self.name} in [{self.lower:g}, {self.upper:g}] {self.unit}{scale}'.rstrip()


@dataclass(frozen=True)
class SearchSpace:
    """The searched dimensions and the values of the gait_controller parameters held fixed."""
    name: str
    dimensions: tuple[Dimension, ...]
    fixed: tuple[tuple[str, Any], ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dimensions)

    def parametrization(self, seed: int):
        """The nevergrad parametrization of this space: an array of one unit coordinate per
        dimension, bounded to [0, 1] (``point_at`` turns it into a point), its random state
        seeded (a study's candidates are then a function of the seed and of the losses told).
        One flat array rather than nevergrad's dict of scalars and choices, whose ask and tell
        cost the study's own process far more (bench/tune.py prints that process's CPU); and a
        choice is a coordinate like the others, its bin, where nevergrad's Choice drew it at
        random from the softmax of learnt weights."""
        import nevergrad as ng
        # as nevergrad's bounded Scalar, per coordinate: starting in the middle, a mutation's
        # sigma a sixth of the range, bouncing on the bounds, samples drawn over the whole range
        p = ng.p.Array(init=[0.5] * len(self.dimensions)).set_mutation(sigma=1.0 / 6)
        p.set_bounds(0.0, 1.0, method='bouncing', full_range_sampling=True)
        p.random_state.seed(seed)
        return p

    def point_at(self, unit) -> dict[str, Any]:
        """The point at unit coordinates (a candidate's value; ``Dimension.at`` per dimension)."""
        coords = [float(u) for u in unit]
        if len(coords) != len(self.dimensions) or not all(math.isfinite(u) for u in coords):
            raise ValueError(f'{len(self.dimensions)} finite unit coordinates wanted, got {unit!r}')
        return {d.name: d.at(u) for d, u in zip(self.dimensions, coords)}

    def point(self, values: Mapping[str, Any]) -> dict[str, Any]:
        """A checked point: every dimension present, within its bounds, plain Python values."""
        missing = [n for n in self.names if n not in values]
        if missing:
            raise ValueError(f'point lacks {", ".join(missing)}')
        return {d.name: d.check(_plain(values[d.name])) for d in self.dimensions}

    def unit_coordinates(self, point: Mapping[str, Any]) -> list[float]:
        return [d.unit_coordinate(point[d.name]) for d in self.dimensions]

    def parameters(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """Every gait_controller parameter this point sets: the fixed ones, then the point's."""
        values = dict(self.fixed)
        values.update(point)
        if 'min_swing_time' in values and 'max_swing_time' not in values:
            # the slowest swing stays above the fastest (validate_config): keep the default gap
            d = ControllerConfig()
            values['max_swing_time'] = max(d.max_swing_time, float(values['min_swing_time']) + 0.1)
        return values

    def holding(self, values: Mapping[str, Any]) -> 'SearchSpace':
        """This space with the named dimensions held at ``values`` instead of searched (e.g.
        step_length at the thesis' 6 mm, to compare gaits at one pace)."""
        dims = {d.name: d for d in self.dimensions}
        unknown = [n for n in values if n not in dims]
        if unknown:
            raise ValueError(f'not searched in the {self.name} space: {", ".join(unknown)} '
                             f'(searched: {", ".join(dims)})')
        held = tuple((n, dims[n].check(v)) for n, v in values.items())
        left = tuple(d for d in self.dimensions if d.name not in values)
        if not left:
            raise ValueError('nothing left to search')
        return SearchSpace(self.name, left, self.fixed + held)

    def config(self, point: Mapping[str, Any], base: ControllerConfig | None = None) -> ControllerConfig:
        """The core controller configuration of a point (``base``: the defaults)."""
        return config_with(self.parameters(point), base)


def config_with(parameters: Mapping[str, Any], base: ControllerConfig | None = None) -> ControllerConfig:
    """``base`` (the defaults) with gait_controller parameters set by name (``free.<rule>``: a
    switch of the free gait's FreeRules, as the node declares them)."""
    base = base or ControllerConfig()
    gait = {k: v for k, v in parameters.items() if k in _GAIT_FIELDS and k != 'free_rules'}
    top = {k: v for k, v in parameters.items() if k in _CONFIG_FIELDS}
    rules = {k[len(RULE_PREFIX):]: v for k, v in parameters.items() if k.startswith(RULE_PREFIX)}
    unknown = set(parameters) - set(gait) - set(top) - {RULE_PREFIX + k for k in rules}
    if unknown:
        raise ValueError(f'not gait_controller parameters: {", ".join(sorted(unknown))}')
    gp = replace(base.gait_params, **gait)
    if rules:
        gp = replace(gp, free_rules=gp.free_rules.with_values(rules))
    return replace(base, gait_params=gp, **top)


def refusal(parameters: Mapping[str, Any]) -> str | None:
    """Why gait_controller would refuse these parameters (``validate_config``), or None."""
    try:
        return validate_config(config_with(parameters))
    except (TypeError, ValueError) as exc:
        return str(exc)


def _plain(value: Any) -> Any:
    """numpy scalars (from nevergrad) as Python values."""
    if hasattr(value, 'item') and not isinstance(value, (str, bytes)):
        return value.item()
    return value


_G = GaitParams()

FREE = SearchSpace('free', (
    Dimension('max_restrictedness', 0.5, 1.3, '', description='R at which a stance leg wants to swing (4.4.3)'),
    Dimension('step_length', 0.002, 0.008, 'm', description='differential leg motion per algorithm cycle'),
    Dimension('swing_distance', 0.03, 0.10, 'm', description='free gait swing length (Eq. 14)'),
    Dimension('foot_height', 0.015, 0.045, 'm', description='swing apex above the ground (Eq. 14)'),
    Dimension('smoothing', 0.02, 0.5, '', log=True, description='Eq. 12 smoothing'),
    # the free gait's rule switches worth searching (tigerbug.gait.free_rules.FreeRules); the two
    # that keep the robot safe (landing_clamp, wait_unsupported) stay on
    Dimension('free.near_band', 0.0, 0.3, '', description='a leg may swing at R >= max - near_band'),
    Dimension('free.priority', choices=('lru', 'fixed', 'adaptive'), description='order legs are checked'),
    Dimension('free.swing_pace', 1.0, 2.5, '', description='swing speed over the stance feet\'s'),
    Dimension('free.yield_to_restricted', choices=(True, False), description='yield to a more restricted neighbour'),
    Dimension('free.stagger', choices=(True, False), description='opposite legs never lift together'),
    Dimension('free.start_in_step', choices=(True, False), description='a walk from standing begins in the tripod\'s phase'),
    Dimension('free.follow_landing', choices=(True, False), description='a leg also lifts the cycle after a neighbour landed'),
), fixed=(('gait', 'free'),))

FIXED = SearchSpace('fixed', (
    Dimension('gait', choices=('tripod', 'ripple', 'wave'), description='duty factor 1/2, 2/3, 5/6'),
    Dimension('step_length', 0.002, 0.008, 'm', description='stance motion per algorithm cycle'),
    Dimension('stride_length', 0.02, 0.07, 'm', description='stance stroke'),
    Dimension('min_swing_time', 0.1, 0.6, 's', description='the fastest swing'),
    Dimension('foot_height', 0.015, 0.045, 'm', description='swing apex above the ground'),
))

SPACES = {s.name: s for s in (FREE, FIXED)}

#: Reference points of the comparison (full gait_controller parameter sets, not only a space's).
#: Thesis 5.3.2, Table 3: the furthest set, max restrictedness 0.95, differential leg motion 6 mm,
#: swing distance 60 mm (foot height and smoothing as the defaults: the thesis gives 0.1 for Eq. 12).
THESIS_BEST = {'gait': 'free', 'max_restrictedness': 0.95, 'step_length': 0.006,
               'swing_distance': 0.060, 'foot_height': _G.foot_height, 'smoothing': 0.1}
#: gait_controller's defaults of the searched parameters, per space.
DEFAULTS = {
    'free': {'gait': 'free', 'max_restrictedness': _G.max_restrictedness, 'step_length': _G.step_length,
             'swing_distance': _G.swing_distance, 'foot_height': _G.foot_height, 'smoothing': _G.smoothing},
    'fixed': {'gait': 'tripod', 'step_length': _G.step_length, 'stride_length': _G.stride_length,
              'min_swing_time': ControllerConfig().min_swing_time, 'foot_height': _G.foot_height},
}


def space_named(name: str) -> SearchSpace:
    try:
        return SPACES[name]
    except KeyError:
        raise ValueError(f'unknown search space {name!r}; known: {", ".join(SPACES)}') from None


__all__ = ['Dimension', 'SearchSpace', 'FREE', 'FIXED', 'SPACES', 'THESIS_BEST', 'DEFAULTS',
           'config_with', 'refusal', 'space_named']
