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
    p = [(float(q[0]), float(q[1])) for q in before]       # a handful of points: plain floats
    c = [(float(q[0]), float(q[1])) for q in after]
    return _planar_motion(p, c)


def _planar_motion(p: list[tuple[float, float]], c: list[tuple[float, float]]) -> tuple[float, float, float, float]:
    n = len(p)
    pmx, pmy = sum(q[0] for q in p) / n, sum(q[1] for q in p) / n
    cmx, cmy = sum(q[0] for q in c) / n, sum(q[1] for q in c) / n
    h00 = h01 = h10 = h11 = 0.0                  # H = (c - cm)^T (p - pm)
    for (px, py), (cx, cy) in zip(p, c):
        ax, ay, bx, by = cx - cmx, cy - cmy, px - pmx, py - pmy
        h00 += ax * bx
        h01 += ax * by
        h10 += ay * bx
        h11 += ay * by
    dyaw = math.atan2(h01 - h10, h00 + h11)
    cs, sn = math.cos(dyaw), math.sin(dyaw)
    tx, ty = pmx - (cs * cmx - sn * cmy), pmy - (sn * cmx + cs * cmy)
    sq = 0.0
    for (px, py), (cx, cy) in zip(p, c):
        ex, ey = px - (cs * cx - sn * cy + tx), py - (sn * cx + cs * cy + ty)
        sq += ex * ex + ey * ey
    return tx, ty, dyaw, math.sqrt(sq / n)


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
        self._cov: tuple[tuple[float, ...], ...] = ((0.0,) * 3,) * 3   # x, y, yaw of the neutral frame
        self._feet: list[tuple[float, ...]] | None = None     # the last cycle's feet and stance legs
        self._stance: list[bool] = []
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
        self.advance(feet, modes, posture, velocity)
        return self.estimate()

    def advance(self, feet: np.ndarray, modes: np.ndarray, posture: BodyPose = NEUTRAL,
                velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """``update`` without building the estimate (a cycle whose estimate nobody reads)."""
        rows = [tuple(map(float, f)) for f in np.asarray(feet, dtype=float).tolist()]
        stance = [m == STANCE for m in np.asarray(modes).tolist()]
        dx = dy = dyaw = res = 0.0
        n = 0
        if self._feet is not None:
            finite = [all(map(math.isfinite, f)) for f in rows]
            used = [a and b and f for a, b, f in zip(stance, self._stance, finite)]
            if sum(used) < 2:           # an exchange of support: the feet landing and lifting
                used = [(a or b) and f for a, b, f in zip(stance, self._stance, finite)]
            n = sum(used)
            if n >= 2:
                dx, dy, dyaw, res = _planar_motion([(f[0], f[1]) for f, u in zip(self._feet, used) if u],
                                                   [(f[0], f[1]) for f, u in zip(rows, used) if u])
            else:
                dt = 1.0 / self.rate_hz
                dx, dy, dyaw = (float(v) * dt for v in velocity)
                self.unobserved_cycles += 1
            self._integrate(dx, dy, dyaw)
        heights = [f[2] for f, st in zip(rows, stance) if st]
        if heights:
            self._height = -(sum(heights) / len(heights))
        self._feet, self._stance = rows, stance
        self._posture = posture
        self._last = (dx, dy, dyaw, n, res)

    def _integrate(self, dx: float, dy: float, dyaw: float) -> None:
        """Compose the cycle's motion (in the old neutral frame) and grow the covariance."""
        c, s = math.cos(self._yaw), math.sin(self._yaw)
        wx, wy = c * dx - s * dy, s * dx + c * dy
        # P' = F P F^T + G Q G^T (the motion's noise is in the body frame, G rotates it into odom;
        # F = [[1, 0, -wy], [0, 1, wx], [0, 0, 1]], Q diagonal), written out for the 3x3
        ds, da = math.hypot(dx, dy), abs(dyaw)
        nz = self.noise
        ql = nz.linear ** 2 * ds                                     # Q = diag(ql, ql, qa)
        qa = nz.angular ** 2 * da + nz.heading_per_metre ** 2 * ds
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = self._cov
        a0, a1, a2 = p00 - wy * p20, p01 - wy * p21, p02 - wy * p22     # rows of F P
        b0, b1, b2 = p10 + wx * p20, p11 + wx * p21, p12 + wx * p22
        c00, c01, c02 = a0 - a2 * wy, a1 + a2 * wx, a2                  # (F P) F^T
        c11, c12, c22 = b1 + b2 * wx, b2, p22
        c10, c20, c21 = b0 - b2 * wy, p20 - p22 * wy, p21 + p22 * wx
        # G Q G^T with G the rotation by yaw: ql I in x, y (a rotation keeps it), qa on yaw
        self._cov = ((c00 + ql, c01, c02), (c10, c11 + ql, c12), (c20, c21, c22 + qa))
        self._x += wx
        self._y += wy
        self._yaw = math.atan2(math.sin(self._yaw + dyaw), math.cos(self._yaw + dyaw))
        self.distance += ds
        self.turned += da

    def update_from(self, out) -> OdometryEstimate:
        """``update`` from a ``tigerbug.controller.ControlOutput``."""
        return self.update(out.feet, out.modes, out.posture, out.velocity)

    def advance_from(self, out) -> None:
        """``advance`` from a ``tigerbug.controller.ControlOutput``."""
        self.advance(out.feet, out.modes, out.posture, out.velocity)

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
        c = self._cov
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
