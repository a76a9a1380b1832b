"""Body posture (thesis 5.2.1, Figures 16-18): translate and rotate the body over fixed feet.

A ``BodyPose`` is the body's pose relative to its neutral pose, expressed in the neutral frame (the
ground-fixed frame that coincides with base_link when the pose is zero). Feet on the ground stay
where they are; what changes is where they are seen from the body, which is what the legs'
inverse kinematics needs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (REP-103 fixed-axis roll, pitch, yaw)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def rpy_from_rotation(r: np.ndarray) -> tuple[float, float, float]:
    """Inverse of ``rotation_rpy`` (pitch in [-pi/2, pi/2])."""
    pitch = math.asin(max(-1.0, min(1.0, -r[2, 0])))
    roll = math.atan2(r[2, 1], r[2, 2])
    yaw = math.atan2(r[1, 0], r[0, 0])
    return roll, pitch, yaw


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of ``rotation_rpy``."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def rpy_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a unit quaternion (normalised here; a zero quaternion raises)."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not n > 1e-9 or not math.isfinite(n):
        raise ValueError('quaternion is zero or not finite')
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


@dataclass(frozen=True)
class BodyPose:
    """Body translation (m) and rotation (rad) relative to the neutral pose."""
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    @property
    def translation(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    @property
    def rotation(self) -> np.ndarray:
        return rotation_rpy(self.roll, self.pitch, self.yaw)

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.x, self.y, self.z, self.roll, self.pitch, self.yaw))

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        """(x, y, z, roll, pitch, yaw): the pose as a vector (``BodyPose(*v)`` builds it back)."""
        return (self.x, self.y, self.z, self.roll, self.pitch, self.yaw)

    def as_array(self) -> np.ndarray:
        """``as_tuple`` as a (6,) array."""
        return np.array(self.as_tuple())

    # The pose arithmetic returns the pose itself where nothing changes (a frozen dataclass is
    # built field by field, a few of them per control cycle).
    def blend(self, other: 'BodyPose', w: float) -> 'BodyPose':
        """The pose a fraction ``w`` of the way from this one to ``other``, componentwise."""
        if other is self or other == self:         # (``is`` first: no tuples compared)
            return self
        return BodyPose(self.x + (other.x - self.x) * w, self.y + (other.y - self.y) * w,
                        self.z + (other.z - self.z) * w, self.roll + (other.roll - self.roll) * w,
                        self.pitch + (other.pitch - self.pitch) * w, self.yaw + (other.yaw - self.yaw) * w)

    def scaled(self, w: float) -> 'BodyPose':
        """Every component times ``w`` (the neutral pose blended towards this one)."""
        return BodyPose(self.x * w, self.y * w, self.z * w, self.roll * w, self.pitch * w, self.yaw * w)

    def raised(self, dz: float) -> 'BodyPose':
        """The same pose ``dz`` m higher."""
        if dz == 0.0:
            return self
        return BodyPose(self.x, self.y, self.z + dz, self.roll, self.pitch, self.yaw)

    def compose(self, delta: 'BodyPose') -> 'BodyPose':
        """Apply a differential move given in the current body frame (5.2.1: changes are made
        with respect to the current posture, so motions compound, Figure 18)."""
        r = self.rotation @ delta.rotation
        t = self.translation + self.rotation @ delta.translation
        roll, pitch, yaw = rpy_from_rotation(r)
        return BodyPose(float(t[0]), float(t[1]), float(t[2]), roll, pitch, yaw)

    @property
    def is_neutral(self) -> bool:
        """This is the neutral pose (``NEUTRAL`` itself, tested first: no fields compared, or equal to it)."""
        return self is NEUTRAL or self == NEUTRAL

    def feet_in_body(self, feet_neutral: np.ndarray) -> np.ndarray:
        """Feet fixed in the neutral frame (6, 3) as seen from the posed body: R^T (p - t) (for the
        neutral pose, R = I and t = 0: the feet as they are, a copy)."""
        if self.is_neutral:
            return np.array(feet_neutral, dtype=float)
        return (np.asarray(feet_neutral) - self.translation) @ self.rotation

    def feet_in_neutral(self, feet_body: np.ndarray) -> np.ndarray:
        """Inverse of ``feet_in_body``."""
        return np.asarray(feet_body) @ self.rotation.T + self.translation


#: The neutral pose (zero translation and rotation): the body as the feet's frame has it.
NEUTRAL = BodyPose()
