"""Conversions between geometry_msgs and the core's types, the one place every node uses.

    set_quaternion(msg.orientation, roll, pitch, yaw)       # REP-103 roll, pitch, yaw -> (x, y, z, w)
    roll, pitch, yaw = rpy_of(msg.orientation)              # ValueError: NaN/inf or zero quaternion
    set_pose(msg.pose, body_pose)                           # geometry_msgs/Pose <- tigerbug.body.BodyPose
    body_pose = body_pose_of(msg.pose)                      # geometry_msgs/Pose -> BodyPose (ValueError)
    msg.position = joint_positions(angles)                  # (n,) or (6, 3) rad -> array('d'), no per-item work

The message objects are duck-typed (any object with the fields), so this module imports no
message package itself.
"""
from __future__ import annotations

import array
import math

import numpy as np

from ..body import BodyPose, quaternion_from_rpy, rpy_from_quaternion


def set_quaternion(q, roll: float, pitch: float, yaw: float) -> None:
    """Fill a geometry_msgs/Quaternion with the rotation of roll, pitch, yaw (rad)."""
    q.x, q.y, q.z, q.w = quaternion_from_rpy(roll, pitch, yaw)


def rpy_of(q) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a geometry_msgs/Quaternion (normalised); ValueError if it has NaN/inf
    or is zero."""
    vals = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in vals):
        raise ValueError('quaternion is not finite')
    return rpy_from_quaternion(*vals)


def set_pose(msg, pose: BodyPose) -> None:
    """Fill a geometry_msgs/Pose with a BodyPose."""
    msg.position.x, msg.position.y, msg.position.z = float(pose.x), float(pose.y), float(pose.z)
    set_quaternion(msg.orientation, pose.roll, pose.pitch, pose.yaw)


def body_pose_of(msg) -> BodyPose:
    """The BodyPose of a geometry_msgs/Pose; ValueError if its orientation is unusable."""
    roll, pitch, yaw = rpy_of(msg.orientation)
    p = msg.position
    return BodyPose(p.x, p.y, p.z, roll, pitch, yaw)


def joint_positions(angles: np.ndarray) -> array.array:
    """A JointState position (float64 sequence) from an array of angles, copied in one go."""
    return array.array('d', np.ascontiguousarray(angles, dtype=float).tobytes())


__all__ = ['body_pose_of', 'joint_positions', 'rpy_of', 'set_pose', 'set_quaternion']
