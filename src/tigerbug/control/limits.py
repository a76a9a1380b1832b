"""The limits of the gait controller's cycle: velocity ramps (acceleration limits), the step cap
(no foot faster than ``step_length`` per cycle nor than the gait swings, the thesis'
differential leg motion, 5.2.1), the joint speed cap (RS-1270, 2.2.2) and the posture's rate limit.
Plain floats: these run once or a few times per cycle on three- and six-vectors."""
from __future__ import annotations

import math

import numpy as np

from ..body import BodyPose
from ..gait.base import BodyStep
from ..kinematics import IKResult

Velocity = tuple[float, float, float]           # vx, vy (m/s), wz (rad/s), base_link


def ramp_velocity(v: Velocity, target: Velocity, max_linear_accel: float, max_angular_accel: float,
                  dt: float) -> Velocity:
    """Velocity one cycle closer to ``target`` within the acceleration limits (the linear part as
    a vector)."""
    dx, dy = target[0] - v[0], target[1] - v[1]
    n = math.hypot(dx, dy)
    lim = max_linear_accel * dt
    if n <= lim:
        vx, vy = target[0], target[1]
    else:
        vx, vy = v[0] + dx * (lim / n), v[1] + dy * (lim / n)
    da = target[2] - v[2]
    lim = max_angular_accel * dt
    wz = target[2] if abs(da) <= lim else v[2] + math.copysign(lim, da)
    return (vx, vy, wz)


def recovery_rate(v: Velocity, max_linear_accel: float, max_angular_accel: float, dt: float) -> float:
    """How much the fraction of the step applied may grow in one cycle without exceeding the
    accelerations (after a cycle was scaled down to keep the feet in reach)."""
    speed, turn = math.hypot(v[0], v[1]), abs(v[2])
    r = math.inf
    if speed > 1e-9:
        r = min(r, max_linear_accel * dt / speed)
    if turn > 1e-9:
        r = min(r, max_angular_accel * dt / turn)
    return r


def _travel(step: BodyStep, points: list[list[float]]) -> float:
    """The farthest any of ``points`` (x, y, ...) moves horizontally in the step: the x-y part of
    ``step.ground_motion(points) - points``, in plain floats (one numpy call, the hypot)."""
    return max(_travels(step, points))


def _travels(step: BodyStep, points: list[list[float]]) -> list[float]:
    """How far each of ``points`` moves horizontally in the step (``_travel``)."""
    c, s = math.cos(step.dyaw), math.sin(step.dyaw)
    ns = -s
    dx, dy = step.dx, step.dy
    # with p - d = (px, py): x' - x = (c px + s py) - x, y' - y = (-s px + c py) - y; the length
    # np.hypot's (abs of a complex number is the same C hypot)
    try:
        return [abs(complex((c * (p[0] - dx) + s * (p[1] - dy)) - p[0], (ns * (p[0] - dx) + c * (p[1] - dy)) - p[1]))
                for p in points]
    except OverflowError:           # a length beyond the largest float: np.hypot's (inf there)
        return np.hypot([(c * (p[0] - dx) + s * (p[1] - dy)) - p[0] for p in points],
                        [(ns * (p[0] - dx) + c * (p[1] - dy)) - p[1] for p in points]).tolist()


def cap_step(step: BodyStep, cap: float, points, fixed: FixedPoints | None = None) -> BodyStep:
    """The step scaled (as a whole: the turning radius stays) so that none of ``points`` (feet on
    the ground, (n, 3): an array or nested lists), nor of the ``fixed`` ones, travels more than
    ``cap`` m in the cycle."""
    if step.is_zero():
        return step
    pts = points if isinstance(points, list) else np.asarray(points, dtype=float).tolist()

    def travel(step: BodyStep) -> float:
        return _travel(step, pts) if fixed is None else fixed.travel_with(step, pts)
    t = travel(step)
    for _ in range(3):          # travel is not quite linear in a scaled step (the rotation)
        if t <= cap or t <= 0.0:
            break
        k = cap / t * (1.0 - 1e-12)
        step = BodyStep(step.dx * k, step.dy * k, step.dyaw * k)
        t = travel(step)
    return step


class FixedPoints:
    """Points that do not change between cycles (the home feet) for ``cap_step``: their farthest
    travel in a step is kept for the next cycle (a command held is the same step)."""

    def __init__(self, points):
        self.rows = np.asarray(points, dtype=float).tolist()
        self._last: tuple[tuple[float, float, float], float] | None = None

    def travel_with(self, step: BodyStep, points: list[list[float]]) -> float:
        """The farthest travel in the step of these points and of ``points``."""
        key = (step.dx, step.dy, step.dyaw)       # a zero's sign does not change a distance
        last = self._last
        if not points:
            t_fixed = t = _travel(step, self.rows)
        elif last is not None and last[0] == key:
            t_fixed, t = last[1], _travel(step, points)
        else:                                       # all at once (one hypot call)
            travels = _travels(step, self.rows + points)
            n = len(self.rows)
            t_fixed, t = max(travels[:n]), max(travels[n:])
            self._last = (key, t_fixed)
        return t_fixed if t_fixed >= t else t       # max(): the farthest of all the points


class JointSpeedLimit:
    """No joint target moves faster than the servos can follow: at most ``max_step`` rad per
    cycle from the angles last commanded."""

    def __init__(self, max_joint_speed: float, rate_hz: float):
        self.max_step = max_joint_speed / rate_hz + 1e-12

    def acceptable(self, ik: IKResult, last_angles: np.ndarray) -> bool:
        """Every foot reached exactly, no joint faster than the limit."""
        # reachable.all() and max|dq| <= max_step (False for a NaN, as the max would be), without
        # numpy's reductions (their setup costs more than six or eighteen values)
        if False in ik.reachable.ravel().tolist():
            return False
        return False not in (np.abs(ik.angles - last_angles) <= self.max_step).ravel().tolist()


def follow_pose(current: BodyPose, target: BodyPose, linear_step: float, angular_step: float) -> BodyPose:
    """``current`` moved towards ``target`` by at most ``linear_step`` m (translation, as a
    vector) and ``angular_step`` rad (roll, pitch, yaw as a vector)."""
    if target is current or target == current:
        return current                  # there already (no new pose)
    c, t = current.as_tuple(), target.as_tuple()
    d = [b - a for a, b in zip(c, t)]
    n = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    if n > linear_step:
        k = linear_step / n
        d[0], d[1], d[2] = d[0] * k, d[1] * k, d[2] * k
    n = math.sqrt(d[3] * d[3] + d[4] * d[4] + d[5] * d[5])
    if n > angular_step:
        k = angular_step / n
        d[3], d[4], d[5] = d[3] * k, d[4] * k, d[5] * k
    return BodyPose(*(a + b for a, b in zip(c, d)))


__all__ = ['Velocity', 'FixedPoints', 'JointSpeedLimit', 'cap_step', 'follow_pose', 'ramp_velocity', 'recovery_rate']
