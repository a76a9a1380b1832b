"""Leg odometry: dead reckoning from the stance feet the gait controller commands.

    odo = LegOdometry()
    est = odo.update(out.feet, out.modes, out.posture)     # once per controller cycle (ControlOutput)
    est.x, est.y, est.yaw, est.pose_covariance              # base_link in odom

A stance foot stays where it is on the ground, so between two cycles the feet that were in stance
in both show how the body moved: the planar rigid motion that maps their positions in the new
neutral body frame onto those in the old one (a least-squares fit, two feet or more). In a cycle
where support changes hands (the tripod: one set lands as the other lifts) the feet in stance in
either cycle are fitted: both sets touch the ground then, and their compromise is what the body
does. With fewer than two feet, the motion the controller says the body made
(``ControlOutput.velocity`` / rate) is integrated and the cycle is counted as unobserved. The motion is integrated
in ``odom`` (origin on the ground under the start position, z up, REP-105). The height is the
body's above its stance feet; the posture the controller applied (``tigerbug.body.BodyPose``)
is composed on top, so the result is base_link's pose.

The estimate is what the controller commanded, not what the robot did: a foot that slips, a servo
that lags or sags, and uneven ground are not seen. Its covariance says so honestly: a random walk
whose variance grows with the distance walked and the angle turned (``OdometryNoise``), propagated
through the heading (a heading error grows a lateral one), never shrinking. Roll, pitch and z are
not dead-reckoned (planar ground assumed): they carry a fixed, large variance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .body import NEUTRAL, BodyPose, quaternion_from_rpy, rotation_rpy, rpy_from_rotation
from .config import parameter
from .gait.base import STANCE


@dataclass(frozen=True)
class OdometryNoise:
    """How fast the odometry's uncertainty grows (1 sigma)."""
    linear: float = parameter(0.05, 'm per sqrt(m) walked: growth of the odometry\'s position sigma',
                              min=0.0, max=1.0, name='odom_linear_noise')
    angular: float = parameter(0.05, 'rad per sqrt(rad) turned: growth of its heading sigma',
                               min=0.0, max=1.0, name='odom_angular_noise')
    heading_per_metre: float = parameter(0.03, 'rad per sqrt(m) walked: heading sigma from walking',
                                         min=0.0, max=1.0, name='odom_heading_noise')
    unobserved: float = 0.2         # rad, m: z, roll and pitch (not dead-reckoned)


@dataclass(frozen=True)
class OdometryEstimate:
    """base_link in odom, its twist in base_link, and their covariances (row-major 6x6, ROS order
    x, y, z, roll, pitch, yaw)."""
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    vx: float                       # m/s, base_link
    vy: float
    wz: float                       # rad/s
    pose_covariance: tuple[float, ...]
    twist_covariance: tuple[float, ...]
    distance: float                 # m walked so far (path length of the neutral frame)
    turned: float                   # rad turned so far (absolute)
    stance_feet: int                # feet the last update was fitted on
    residual: float                 # m, rms misfit of those feet (0 for the controller's own feet)
    unobserved_cycles: int          # cycles with fewer than two stance feet to fit
                                    # (the commanded velocity was integrated instead)

    @property
    def quaternion(self) -> tuple[float, float, float, float]:
        return quaternion_from_rpy(self.roll, self.pitch, self.yaw)


def planar_motion(before: np.ndarray, after: np.ndarray) -> tuple[float, float, float, float]:
    """The rigid planar motion (dx, dy, dyaw) of the body between two views of fixed ground points
    (n, 2+) in the body frame: ``before = R(dyaw) after + (dx, dy)``, least squares over n >= 2
    points (the 2-D Kabsch solution). Returns (dx, dy, dyaw, rms residual)."""
    p = np.asarray(before, dtype=float)[:, :2]
    c = np.asarray(after, dtype=float)[:, :2]
    pm, cm = p.mean(axis=0), c.mean(axis=0)
    h = (c - cm).T @ (p - pm)
    dyaw = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    cs, sn = math.cos(dyaw), math.sin(dyaw)
    r = np.array([[cs, -sn], [sn, cs]])
    t = pm - r @ cm
    res = p - (c @ r.T + t)
    return float(t[0]), float(t[1]), dyaw, float(math.sqrt(np.mean(np.sum(res * res, axis=1))))


@dataclass
class LegOdometry:
    """See the module docstring. ``rate_hz`` gives the twist (the controller's cycle rate)."""
    rate_hz: float = 50.0
    noise: OdometryNoise = field(default_factory=OdometryNoise)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        """Start over at (x, y, yaw) in odom with zero uncertainty."""
        self._x, self._y, self._yaw = float(x), float(y), float(yaw)
        self._cov = np.zeros((3, 3))            # x, y, yaw of the neutral frame
        self._feet: np.ndarray | None = None
        self._stance: np.ndarray | None = None
        self.distance = 0.0
        self.turned = 0.0
        self.unobserved_cycles = 0
        self._last = (0.0, 0.0, 0.0, 0, 0.0)   # dx, dy, dyaw, feet, residual of the last update
        self._height = 0.0
        self._posture = NEUTRAL

    def update(self, feet: np.ndarray, modes: np.ndarray, posture: BodyPose = NEUTRAL,
               velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> OdometryEstimate:
        """One controller cycle: the feet (6, 3) in the neutral body frame, the legs' modes, the
        posture applied, and the body velocity (vx, vy, wz in the neutral frame) the controller
        applied, used only where too few feet stayed in stance. Returns the estimate after it."""
        feet = np.asarray(feet, dtype=float)
        stance = np.asarray(modes) == STANCE
        dx = dy = dyaw = res = 0.0
        n = 0
        if self._feet is not None:
            finite = np.all(np.isfinite(feet), axis=1)
            used = stance & self._stance & finite
            if used.sum() < 2:          # an exchange of support: the feet landing and lifting
                used = (stance | self._stance) & finite
            n = int(used.sum())
            if n >= 2:
                dx, dy, dyaw, res = planar_motion(self._feet[used], feet[used])
            else:
                dt = 1.0 / self.rate_hz
                dx, dy, dyaw = (float(v) * dt for v in velocity)
                self.unobserved_cycles += 1
            self._integrate(dx, dy, dyaw)
        if stance.any():
            self._height = float(-np.mean(feet[stance, 2]))
        self._feet, self._stance = feet.copy(), stance
        self._posture = posture
        self._last = (dx, dy, dyaw, n, res)
        return self.estimate()

    def _integrate(self, dx: float, dy: float, dyaw: float) -> None:
        """Compose the cycle's motion (in the old neutral frame) and grow the covariance."""
        c, s = math.cos(self._yaw), math.sin(self._yaw)
        wx, wy = c * dx - s * dy, s * dx + c * dy
        # P' = F P F^T + G Q G^T (the motion's noise is in the body frame, G rotates it into odom)
        f = np.array([[1.0, 0.0, -wy], [0.0, 1.0, wx], [0.0, 0.0, 1.0]])
        ds, da = math.hypot(dx, dy), abs(dyaw)
        nz = self.noise
        q = np.diag([nz.linear ** 2 * ds, nz.linear ** 2 * ds,
                     nz.angular ** 2 * da + nz.heading_per_metre ** 2 * ds])
        g = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self._cov = f @ self._cov @ f.T + g @ q @ g.T
        self._x += wx
        self._y += wy
        self._yaw = math.atan2(math.sin(self._yaw + dyaw), math.cos(self._yaw + dyaw))
        self.distance += ds
        self.turned += da

    def update_from(self, out) -> OdometryEstimate:
        """``update`` from a ``tigerbug.controller.ControlOutput``."""
        return self.update(out.feet, out.modes, out.posture, out.velocity)

    def estimate(self) -> OdometryEstimate:
        """base_link in odom: the neutral frame's planar pose at the stance height, then the posture."""
        p = self._posture
        rp = p.rotation
        r_n = rotation_rpy(0.0, 0.0, self._yaw)
        t = np.array([self._x, self._y, self._height]) + r_n @ p.translation
        roll, pitch, yaw = rpy_from_rotation(r_n @ rp)
        dx, dy, dyaw, n, res = self._last
        # twist in base_link: the neutral frame's velocity seen from the posed body
        v = rp.T @ np.array([dx, dy, 0.0]) * self.rate_hz
        u = self.noise.unobserved ** 2
        # pose: x, y, yaw from the filter; z, roll, pitch unobserved (row-major 6x6, built as a list)
        c = self._cov.tolist()
        cov = [0.0] * 36
        for i, a in enumerate((0, 1, 5)):
            for j, b in enumerate((0, 1, 5)):
                cov[6 * a + b] = c[i][j]
        cov[14] = cov[21] = cov[28] = u
        # twist: one cycle's increment of the random walk, as a rate
        ds, da = math.hypot(dx, dy), abs(dyaw)
        nz = self.noise
        tw = [0.0] * 36
        tw[0] = tw[7] = nz.linear ** 2 * max(ds, 1e-6) * self.rate_hz ** 2
        tw[14] = tw[21] = tw[28] = u
        tw[35] = (nz.angular ** 2 * max(da, 1e-6) + nz.heading_per_metre ** 2 * ds) * self.rate_hz ** 2
        return OdometryEstimate(
            x=float(t[0]), y=float(t[1]), z=float(t[2]), roll=roll, pitch=pitch, yaw=yaw,
            vx=float(v[0]), vy=float(v[1]), wz=dyaw * self.rate_hz,
            pose_covariance=tuple(cov), twist_covariance=tuple(tw),
            distance=self.distance, turned=self.turned, stance_feet=n, residual=res,
            unobserved_cycles=self.unobserved_cycles)


__all__ = ['LegOdometry', 'OdometryEstimate', 'OdometryNoise', 'planar_motion']
