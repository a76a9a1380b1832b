"""An IMU mounted rotated on the body: its reading as the body's attitude.

sensor_msgs/Imu's orientation is the attitude of the message's frame (``header.frame_id``), not of
base_link. With ``r_base_imu`` the IMU frame's orientation in base_link (from the URDF, or given),
the body's attitude is R_world_base = R_world_imu R_base_imu^T.
"""
from __future__ import annotations

import numpy as np

from .body import rotation_rpy, rpy_from_quaternion, rpy_from_rotation


def body_attitude(q_imu: tuple[float, float, float, float], r_base_imu: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of base_link from the IMU's orientation quaternion (x, y, z, w) and the
    IMU frame's rotation in base_link (3x3). ValueError for a zero or non-finite quaternion."""
    r_world_imu = rotation_rpy(*rpy_from_quaternion(*q_imu))
    return rpy_from_rotation(r_world_imu @ np.asarray(r_base_imu, dtype=float).T)


__all__ = ['body_attitude']
