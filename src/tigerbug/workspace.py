"""Where TigerBug's feet can go: home and resting stances, reachability, and checks of gait
parameters against the reachable workspace (so a command is scaled down, never sent unreachable).
The fixed gaits' envelope (a stride and foot height in every direction) is ``tigerbug.gait.envelope``.

The reachable set is whatever the closed-form inverse kinematics reaches exactly inside the
Table 1 limits (``tigerbug.kinematics.inverse_kinematics``). At the servo-centre stance all six
legs can stroke about +-58 mm together in x and in y (docs/model.md, "The zero offsets, and why").
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .kinematics import foot_positions, inverse_kinematics
from .model import STANDING_ANGLES, TIGERBUG, RobotModel

#: Foot height below base_link at the servo-centre standing pose (m): 0.106.
STANDING_HEIGHT = float(-foot_positions(STANDING_ANGLES)[0, 2])


def home_feet(model: RobotModel = TIGERBUG, ground_z: float | None = None) -> np.ndarray:
    """Home stance (6, 3): every foot where the servo-centre stance puts it in x-y (0.239 m from
    the body centre, under its hip's direction), at height ``ground_z`` (default: that stance's)."""
    feet = foot_positions(STANDING_ANGLES, model)
    if ground_z is not None:
        feet[:, 2] = ground_z
    return feet


def resting_feet(height: float, model: RobotModel = TIGERBUG) -> np.ndarray:
    """The resting pose (body down, as after power-on): feet at the home x-y, ``height`` m below
    base_link. Rising to the standing pose then only moves the body up over fixed feet."""
    return home_feet(model, -abs(height))


def reachable(feet_body: np.ndarray, model: RobotModel = TIGERBUG, tol: float = 1e-6) -> np.ndarray:
    """(6,) bool: each foot target (base_link) is reached exactly within the joint limits."""
    return inverse_kinematics(feet_body, model, tol=tol).reachable


def all_reachable(feet_body: np.ndarray, model: RobotModel = TIGERBUG, tol: float = 1e-6) -> bool:
    return bool(np.all(reachable(feet_body, model, tol)))


def largest_fraction(ok: Callable[[float], bool], iterations: int = 6) -> float:
    """Largest alpha in [0, 1] with ``ok(alpha)`` (bisection; ``ok(0)`` is assumed true), to
    scale a command down until no foot leaves its workspace. Returns 1.0 if ``ok(1.0)``."""
    if ok(1.0):
        return 1.0
    lo, hi = 0.0, 1.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


#: ``check_rise_path``'s answers by (resting_height, standing_height, samples, id(model)): (model, answer)
_RISE_PATHS: dict[tuple, tuple[RobotModel, str | None]] = {}


def check_rise_path(resting_height: float, standing_height: float, model: RobotModel = TIGERBUG,
                    samples: int = 11) -> str | None:
    """None if every pose from resting to standing (feet fixed at home x-y) is reachable. (The
    answer is kept: a tuning study asks it for every candidate, of the same two heights.)"""
    key = (resting_height, standing_height, samples, id(model))
    kept = _RISE_PATHS.get(key)
    if kept is not None and kept[0] is model:
        return kept[1]
    if len(_RISE_PATHS) >= 256:
        _RISE_PATHS.clear()
    answer = _rise_path(resting_height, standing_height, model, samples)
    _RISE_PATHS[key] = (model, answer)
    return answer


def _rise_path(resting_height: float, standing_height: float, model: RobotModel, samples: int) -> str | None:
    if resting_height >= standing_height:
        return (f'resting_height {resting_height:.3f} m must be below standing_height '
                f'{standing_height:.3f} m (the body is lower when resting)')
    for h in np.linspace(resting_height, standing_height, samples):
        r = reachable(resting_feet(h, model), model)
        if not np.all(r):
            return f'the feet cannot reach {h:.3f} m below the body at the home stance'
    return None


__all__ = ['STANDING_HEIGHT', 'all_reachable', 'check_rise_path', 'home_feet', 'largest_fraction',
           'reachable', 'resting_feet']
