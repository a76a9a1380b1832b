"""The fixed gaits' envelope: can every leg make a stance stroke of a given length through the
middle of its workspace, in every direction and turning, and swing back over it on the Eq. 14
arch? ``check_gait_envelope`` answers for a gait controller's parameters (``stride_length``,
``foot_height``, ``standing_height``); ``common_stroke`` is the half-stroke all legs can make
together in one direction."""
from __future__ import annotations

import math

import numpy as np

from ..model import LEG_COUNT, TIGERBUG, RobotModel
from ..workspace import STANDING_HEIGHT, all_reachable, home_feet, reachable
from .swing import swing_point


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
    the same way) -- the envelope a fixed gait uses at that stride -- then turning on the spot
    both ways (every foot along its own tangent, the arch first). (Every stroke and arch in one
    batch: the same values as direction by direction.)"""
    home = home_feet(model, ground_z)
    us = np.linspace(0.0, 1.0, samples)
    half = []                                                               # each block's d
    for i in range(directions):
        a = 2 * math.pi * i / directions
        half.append(np.broadcast_to(np.array([math.cos(a), math.sin(a), 0.0]) * stroke / 2, (LEG_COUNT, 3)))
    tangent = np.stack([-np.sin(model.leg_angles), np.cos(model.leg_angles), np.zeros(LEG_COUNT)], axis=1)
    half += [sign * tangent * stroke / 2 for sign in (-1.0, 1.0)]
    d = np.stack(half)[:, None]                                             # (blocks, 1, 6, 3)
    shape = (len(half), samples, LEG_COUNT, 3)
    stance = home - d + 2 * d * us[None, :, None, None]                     # stance strokes
    progress = np.broadcast_to(us[None, :, None], shape[:3])
    arch = swing_point(np.broadcast_to(home + d, shape), np.broadcast_to(home - d, shape), progress,
                       foot_height, ground_z)                               # Eq. 14 back over them
    pairs = np.stack([stance, arch], axis=2)                                # (blocks, samples, 2, 6, 3)
    pairs[directions:] = pairs[directions:, :, ::-1].copy()                 # turning: arch, then stance
    return pairs.reshape(-1, LEG_COUNT, 3)


def check_gait_envelope(stride_length: float, foot_height: float, standing_height: float,
                        model: RobotModel = TIGERBUG) -> str | None:
    """None if a fixed gait with this stride and foot height stays reachable at this standing
    height in every direction (and turning); otherwise the reason."""
    pts = swing_arch_points(stride_length, foot_height, -standing_height, model=model)
    ok = reachable(pts, model)                  # (n, 6): every stance of the envelope in one call
    bad = np.flatnonzero(~ok.all(axis=1))
    if len(bad):
        r = ok[bad[0]]                          # the first stance that leaves the workspace
        return (f'stride_length {stride_length:.3f} m with foot_height {foot_height:.3f} m at '
                f'standing_height {standing_height:.3f} m leaves the reachable workspace of leg '
                f'{int(np.flatnonzero(~r)[0]) + 1} (the common stroke there is about '
                f'+-{common_stroke(0.0, -standing_height, model) * 1000:.0f} mm)')
    return None


__all__ = ['check_gait_envelope', 'common_stroke', 'swing_arch_points']
