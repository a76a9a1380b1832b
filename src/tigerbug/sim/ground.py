"""The virtual ground: a plane through the world origin, tilted by slope_roll / slope_pitch.

World frame = ``odom``: gravity-aligned, z up (REP-103). The plane's attitude is
R_g = Rz(0) Ry(slope_pitch) Rx(slope_roll) (``tigerbug.body.rotation_rpy``); its normal is R_g e_z.
A body standing on the plane with its legs in the neutral stance has the attitude R_g: that is what
an inclinometer on it reads (roll = slope_roll, pitch = slope_pitch).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..body import rotation_rpy

GRAVITY = np.array([0.0, 0.0, -9.80665])        # m/s^2 in the world frame


@dataclass(frozen=True)
class Ground:
    slope_roll: float = 0.0     # rad, rotation of the plane about the world x axis
    slope_pitch: float = 0.0    # rad, about the world y axis
    rotation: np.ndarray = field(init=False, repr=False, compare=False)
    normal: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        r = rotation_rpy(self.slope_roll, self.slope_pitch, 0.0)
        object.__setattr__(self, 'rotation', r)
        object.__setattr__(self, 'normal', r[:, 2].copy())

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of world points (..., 3) above the plane (negative = below)."""
        return np.asarray(points) @ self.normal

    def project(self, points: np.ndarray) -> np.ndarray:
        """Nearest points on the plane (..., 3)."""
        points = np.asarray(points)
        return points - np.multiply.outer(points @ self.normal, self.normal)

    def project_along_gravity(self, point: np.ndarray) -> np.ndarray:
        """Where a vertical line through ``point`` meets the plane (the centre of mass projection)."""
        point = np.asarray(point, dtype=float)
        nz = self.normal[2]
        return point - np.array([0.0, 0.0, (point @ self.normal) / nz])

    def to_plane(self, points: np.ndarray) -> np.ndarray:
        """World points (..., 3) -> 2-D coordinates in the plane (the plane frame's x, y)."""
        return (np.asarray(points) @ self.rotation)[..., :2]
