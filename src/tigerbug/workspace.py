"""Where TigerBug's feet can go: home and resting stances, reachability, and checks of gait
parameters against the reachable workspace (so a command is scaled down, never sent unreachable).

The reachable set is whatever the closed-form inverse kinematics reaches exactly inside the
Table 1 limits (``tigerbug.kinematics.inverse_kinematics``). At the servo-centre stance all six
legs can stroke about +-58 mm together in x and in y (docs/model.md, "The zero offsets, and why").
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .kinematics import foot_positions, inverse_kinematics
from .model import LEG_COUNT, STANDING_ANGLES, TIGERBUG, RobotModel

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


def common_stroke(direction_deg: float, ground_z: float = -STANDING_HEIGHT,
                  model: RobotModel = TIGERBUG, limit: float = 0.2, resolution: float = 5e-4) -> float:
    """Largest s (m) such that all six feet reach home +- s along ``direction_deg`` (body frame)
    at height ``ground_z``: the half-stroke every leg can make together in that direction."""
    d = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg)), 0.0])
    home = home_feet(model, ground_z)
    s = 0.0
    while s + resolution <= limit:
        t = s + resolution
        if not (all_reachable(home + t * d, model) and all_reachable(home - t * d, model)):
            break
        s = t
    return s


def swing_arch_points(stroke: float, foot_height: float, ground_z: float, directions: int = 12,
                      samples: int = 9, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Foot positions (n, 6, 3) of a stance stroke of length ``stroke`` centred on home and the
    Eq. 14 swing arch back over it, in ``directions`` evenly spread directions (every leg moving
    the same way) -- the envelope a fixed gait uses at that stride."""
    from .gait.swing import swing_point
    home = home_feet(model, ground_z)
    out = []
    for i in range(directions):
        a = 2 * math.pi * i / directions
        d = np.array([math.cos(a), math.sin(a), 0.0]) * stroke / 2
        for u in np.linspace(0.0, 1.0, samples):
            out.append(home - d + 2 * d * u)                                    # stance stroke
            out.append(swing_point(home + d, home - d, np.full(LEG_COUNT, u), foot_height, ground_z))
    # turning on the spot: every foot along its own tangent
    tangent = np.stack([-np.sin(model.leg_angles), np.cos(model.leg_angles), np.zeros(LEG_COUNT)], axis=1)
    for sign in (-1.0, 1.0):
        d = sign * tangent * stroke / 2
        for u in np.linspace(0.0, 1.0, samples):
            out.append(swing_point(home + d, home - d, np.full(LEG_COUNT, u), foot_height, ground_z))
            out.append(home - d + 2 * d * u)
    return np.array(out)


def check_gait_envelope(stride_length: float, foot_height: float, standing_height: float,
                        model: RobotModel = TIGERBUG) -> str | None:
    """None if a fixed gait with this stride and foot height stays reachable at this standing
    height in every direction (and turning); otherwise the reason."""
    pts = swing_arch_points(stride_length, foot_height, -standing_height, model=model)
    for feet in pts:
        r = reachable(feet, model)
        if not np.all(r):
            return (f'stride_length {stride_length:.3f} m with foot_height {foot_height:.3f} m at '
                    f'standing_height {standing_height:.3f} m leaves the reachable workspace of leg '
                    f'{int(np.flatnonzero(~r)[0]) + 1} (the common stroke there is about '
                    f'+-{common_stroke(0.0, -standing_height, model) * 1000:.0f} mm)')
    return None


def check_rise_path(resting_height: float, standing_height: float, model: RobotModel = TIGERBUG,
                    samples: int = 11) -> str | None:
    """None if every pose from resting to standing (feet fixed at home x-y) is reachable."""
    if resting_height >= standing_height:
        return (f'resting_height {resting_height:.3f} m must be below standing_height '
                f'{standing_height:.3f} m (the body is lower when resting)')
    for h in np.linspace(resting_height, standing_height, samples):
        r = reachable(resting_feet(h, model), model)
        if not np.all(r):
            return f'the feet cannot reach {h:.3f} m below the body at the home stance'
    return None


__all__ = ['STANDING_HEIGHT', 'home_feet', 'resting_feet', 'reachable', 'all_reachable',
           'largest_fraction', 'common_stroke', 'swing_arch_points', 'check_gait_envelope',
           'check_rise_path']
