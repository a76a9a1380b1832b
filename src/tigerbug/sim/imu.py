"""The virtual IMU at the body: a noisy reading of a body's true motion (``SimState``).

    imu = ImuModel(orientation_stddev=0.002, seed=1)
    r = imu.read(state)        # r.orientation (x, y, z, w), r.angular_velocity, r.linear_acceleration

What it reads (base_link frame, REP-145 conventions as sensor_msgs/Imu):
  orientation          the body's attitude in ``odom`` (roll/pitch w.r.t. gravity: the thesis'
                       inclinometer; yaw the simulation's heading), roll and pitch each perturbed
                       by N(0, orientation_stddev^2)
  angular_velocity     the body's angular velocity + N(0, gyro_stddev^2) per axis
  linear_acceleration  the specific force (acceleration minus gravity: at rest it reads +g up)
                       + N(0, accel_stddev^2) per axis; the MuJoCo body gives the dynamic value,
                       the kinematic body the quasi-static one
Covariances are diag(stddev^2) with a floor of 1e-8 (a zero covariance would claim a perfect
sensor; -1 in element 0 would mean "no data", which is never the case here). Yaw carries no noise
but the same variance is reported for it. Same seed + same states = the same readings.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body import quaternion_from_rpy, rpy_from_rotation

COVARIANCE_FLOOR = 1e-8


@dataclass(frozen=True)
class ImuReading:
    orientation: tuple[float, float, float, float]     # quaternion (x, y, z, w)
    angular_velocity: np.ndarray                       # (3,) rad/s
    linear_acceleration: np.ndarray                    # (3,) m/s^2
    orientation_covariance: tuple[float, ...]          # row-major 3x3
    angular_velocity_covariance: tuple[float, ...]
    linear_acceleration_covariance: tuple[float, ...]
    roll: float                                        # rad, the noisy roll/pitch of orientation
    pitch: float


def _diag(sd: float) -> tuple[float, ...]:
    v = max(sd * sd, COVARIANCE_FLOOR)
    return (v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v)


class ImuModel:
    """Noise model of the body's IMU; defaults: 0.002 rad inclinometer noise (the virtual robot's
    setting before the physics backend), 0.01 rad/s gyro, 0.1 m/s^2 accelerometer (assumptions
    of a hobby-grade MEMS IMU; the thesis' robot had only an inclinometer)."""

    def __init__(self, orientation_stddev: float = 0.002, gyro_stddev: float = 0.01,
                 accel_stddev: float = 0.1, seed: int | None = 0):
        for name, v in (('orientation_stddev', orientation_stddev), ('gyro_stddev', gyro_stddev),
                        ('accel_stddev', accel_stddev)):
            if not (v >= 0.0 and np.isfinite(v)):
                raise ValueError(f'{name}: must be a finite number >= 0, got {v!r}')
        self.orientation_stddev = float(orientation_stddev)
        self.gyro_stddev = float(gyro_stddev)
        self.accel_stddev = float(accel_stddev)
        self._rng = np.random.default_rng(seed)

    def read(self, state) -> ImuReading:
        roll, pitch, yaw = rpy_from_rotation(state.rotation)
        rng = self._rng
        sd_o, sd_w, sd_a = self.orientation_stddev, self.gyro_stddev, self.accel_stddev
        if sd_o > 0:
            roll += float(rng.normal(0.0, sd_o))
            pitch += float(rng.normal(0.0, sd_o))
        w = np.asarray(state.angular_velocity, dtype=float).copy()
        if sd_w > 0:
            w += rng.normal(0.0, sd_w, 3)
        a = state.specific_force
        a = np.asarray(a, dtype=float).copy() if a is not None else \
            state.rotation.T @ np.array([0.0, 0.0, 9.80665])
        if sd_a > 0:
            a += rng.normal(0.0, sd_a, 3)
        return ImuReading(quaternion_from_rpy(roll, pitch, yaw), w, a, _diag(sd_o), _diag(sd_w),
                          _diag(sd_a), roll, pitch)
