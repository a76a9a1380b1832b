"""Gaits: the periodic fixed gaits (tripod, ripple, wave) and the restrictedness free gait.

The registry ``GAITS`` maps a gait name to a factory; ``make_gait`` builds a gait from the legs'
*current* feet and modes, so switching gaits (at any point of a walk) never resets a leg:

    gait = make_gait('ripple', old.feet, old.modes, params, model, ground_z=old.ground_z)

A factory is called as ``factory(feet, modes, params, model, **kw)`` with

    feet    (6, 3) ndarray, foot positions in the neutral body frame (tigerbug.gait.base), m;
            legs in swing may be in the air (the new gait continues their swing from there)
    modes   (6,) uint8, STANCE (0) / SWING (1)
    params  tigerbug.gait.base.GaitParams (or None for the defaults)
    model   tigerbug.model.RobotModel
    kw      optional keywords; the gait controller passes ``ground_z`` (float, z of the ground in
            the neutral frame: the stance feet's z) -- a gait must accept it

and returns a ``tigerbug.gait.base.Gait``: the whole interface the gait controller uses is
declared there (``name``, ``params``, ``ground_z``, ``cycle``, ``feet``, ``modes``,
``body_moved``, ``walking``, ``pattern_name``, ``converged_cycle``, ``reports_restrictedness``,
``set_params``, ``max_travel_per_cycle``, and a cycle as a pure ``transition`` plus an explicit
``commit``; ``step`` is both). ``tigerbug.gait.base.GaitBase`` implements the transition/commit
mechanics for a gait that keeps its state in a ``LegsState`` dataclass, as both gaits here do.

A class with the constructor ``Cls(feet, modes, params=None, model=TIGERBUG, *, ground_z=None,
...)`` is itself such a factory. The free gait is registered with one line:

    GAITS['free'] = _lazy('tigerbug.gait.free', 'FreeGait')
"""
from __future__ import annotations

import importlib
from typing import Callable

from ..model import TIGERBUG, RobotModel
from .base import GaitParams
from .periodic import PATTERNS, PeriodicGait


def _periodic(name: str) -> Callable:
    def factory(feet, modes, params: GaitParams | None = None, model: RobotModel = TIGERBUG, **kw):
        return PeriodicGait(PATTERNS[name], feet, modes, params, model, **kw)
    factory.__name__ = f'make_{name}'
    return factory


def _lazy(module: str, attr: str) -> Callable:
    """A factory that imports ``module.attr`` on first use (keeps ``import tigerbug.gait`` light)."""
    def factory(*args, **kw):
        return getattr(importlib.import_module(module), attr)(*args, **kw)
    factory.__name__ = f'make_{attr}'
    return factory


#: name -> factory(feet, modes, params, model, **kw)
GAITS: dict[str, Callable] = {name: _periodic(name) for name in PATTERNS}
GAITS['free'] = _lazy('tigerbug.gait.free', 'FreeGait')


def gait_names() -> tuple[str, ...]:
    """Names of the registered gaits, in registration order."""
    return tuple(GAITS)


def make_gait(name: str, feet, modes, params: GaitParams | None = None, model: RobotModel = TIGERBUG,
              **kw):
    """Build gait ``name`` from the current ``feet`` and ``modes`` (see the module docstring)."""
    try:
        factory = GAITS[name]
    except KeyError:
        raise ValueError(f"unknown gait {name!r}; known: {', '.join(GAITS)}") from None
    return factory(feet, modes, params, model, **kw)


__all__ = ['GAITS', 'gait_names', 'make_gait', 'PeriodicGait', 'PATTERNS']
