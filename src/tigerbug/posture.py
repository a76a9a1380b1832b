"""Posture control with an inclinometer (thesis 5.2.1, 6.1.3): keep the body level on a gradient.

The output is the body posture (``tigerbug.body.BodyPose``: the body relative to its neutral pose,
in the neutral frame, which on the ground is parallel to the ground) that the gait controller
walks with. It is the operator's offset (`body_pose_cmd`) combined with a roll/pitch correction
that makes the body parallel to the horizontal (6.1.3):

* the inclinometer's roll/pitch (body attitude w.r.t. gravity) goes through a first-order low-pass
  (``filter_time_constant``) against its noise;
* the correction integrates the attitude error: d(correction)/dt = -gain * (measured - wanted),
  where "wanted" is the operator's roll/pitch, now relative to level; an integral loop needs no
  model of the gradient and ends with zero error whatever the slope (the measured attitude
  includes the correction already applied);
* the output moves towards operator offset + correction at most ``max_rate`` rad/s and
  ``max_linear_rate`` m/s (no jumps for the legs), and the correction is bounded by ``max_tilt``;
* it is clamped to what the legs can reach: every foot of the home stance, and of that stance
  shifted by +-``reach_margin`` in x and in y (room for the gait's strides), must stay reachable
  (closed-form IK inside the Table 1 limits). If it is not, the output stops where it still is
  (bisection along the step) and ``limited`` says so.
* the correction is always what the output holds (output minus operator offset): where the rate
  limit or the reach stopped the output, the integral stops too (no wind-up, no overshoot).

With ``leveling`` off the correction returns to zero (rate limited) and the output is the
operator's offset alone.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .body import NEUTRAL, BodyPose
from .control.limits import follow_pose
from .gait.base import STANCE, Footing
from .config import parameter
from .kinematics import all_reachable, foot_positions
from .model import STANDING_ANGLES, TIGERBUG, RobotModel


@dataclass
class PostureParams:
    """The leveling's settings; each is a posture_controller parameter of the same name."""
    leveling: bool = parameter(True, 'keep the body parallel to the horizontal from the inclinometer (6.1.3)')
    gain: float = parameter(2.0, 'integral gain of the roll/pitch correction, 1/s', min=0.0, max=50.0)
    filter_time_constant: float = parameter(0.2, 'inclinometer low-pass time constant, s', min=0.0, max=10.0)
    max_rate: float = parameter(0.2, 'rate limit of the output roll/pitch/yaw, rad/s', min=0.001, max=10.0)
    max_linear_rate: float = parameter(0.05, 'rate limit of the output translation, m/s',
                                       min=0.0001, max=5.0)
    max_tilt: float = parameter(0.4, 'bound of the roll and of the pitch correction, rad', min=0.0, max=1.0)
    reach_margin: float = parameter(0.03, 'm of stride (x and y) every foot must keep reachable',
                                    min=0.0, max=0.1)
    imu_timeout: float = parameter(0.5, 's after which an attitude is too old to level on',
                                   min=0.01, max=60.0)


@dataclass
class PostureOutput:
    pose: BodyPose                      # the posture to walk with
    limited: bool                       # the legs' reach stopped it short of the target
    correction: tuple[float, float]     # rad, the roll/pitch correction in the output
    wanted: BodyPose                    # operator offset + correction, before rate limit and reach
    attitude: tuple[float, float] | None = None     # filtered inclinometer roll/pitch, rad
    imu_fresh: bool = False


class LowPass:
    """First-order low-pass y' = (x - y) / tau, exact for a step held over dt."""

    def __init__(self, tau: float):
        self.tau = tau
        self.value: np.ndarray | None = None

    def update(self, x, dt: float) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if self.value is None or self.tau <= 0.0:
            self.value = x.copy()
        else:
            self.value = self.value + (1.0 - math.exp(-max(dt, 0.0) / self.tau)) * (x - self.value)
        return self.value


class Reach:
    """Can the legs hold a posture with room for strides? (IK of the stance variants)."""

    def __init__(self, model: RobotModel = TIGERBUG, stance: np.ndarray | None = None,
                 margin: float = 0.03):
        self.model = model
        home = foot_positions(STANDING_ANGLES, model) if stance is None else np.asarray(stance, float)
        shifts = [(0.0, 0.0)] + ([(margin, 0.0), (-margin, 0.0), (0.0, margin), (0.0, -margin)]
                                 if margin > 0 else [])
        self.stances = [home + np.array([dx, dy, 0.0]) for dx, dy in shifts]
        self._last: tuple | None = None        # (start, target, result) of the last farthest()

    @property
    def stances(self) -> list[np.ndarray]:
        """The stance variants (each (6, 3), feet in the neutral frame) a posture must reach."""
        return self._stances

    @stances.setter
    def stances(self, value: list[np.ndarray]) -> None:
        self._stances = value
        self._stacked = np.stack(value)          # (k, 6, 3): one IK call checks them all
        self._last = None

    def ok(self, pose: BodyPose) -> bool:
        return all_reachable(pose.feet_in_body(self._stacked), self.model)

    def farthest(self, start: BodyPose, target: BodyPose, iterations: int = 10) -> tuple[BodyPose, bool]:
        """The pose nearest ``target`` on the straight line from ``start`` that the legs reach;
        (pose, limited). ``start`` is assumed reachable (if it is not, it is returned). The same
        question asked again (a posture held, message after message) is answered from memory."""
        last = self._last
        if last is not None and last[0] == start and last[1] == target:
            return last[2]
        result = self._farthest(start, target, iterations)
        self._last = (start, target, result)
        return result

    def _farthest(self, start: BodyPose, target: BodyPose, iterations: int) -> tuple[BodyPose, bool]:
        if self.ok(target):
            return target, False
        a, b = start.as_array(), target.as_array()
        if not self.ok(start):
            return start, True
        lo, hi = 0.0, 1.0
        for _ in range(iterations):
            mid = (lo + hi) / 2
            if self.ok(BodyPose(*(a + (b - a) * mid))):
                lo = mid
            else:
                hi = mid
        return BodyPose(*(a + (b - a) * lo)), True


class PostureController:
    """The leveling core. Feed ``update_attitude`` with each inclinometer reading and
    ``set_command`` with the operator's offset; call ``step(dt)`` at a fixed rate."""

    def __init__(self, params: PostureParams | None = None, model: RobotModel = TIGERBUG,
                 stance: np.ndarray | None = None):
        self.params = params or PostureParams()
        self.model = model
        self._stance = stance
        self.configure(self.params)
        self.command = BodyPose()
        self.command_limited = False
        self.correction = np.zeros(2)
        self.output = BodyPose()
        self.limited = False
        self._attitude_age = math.inf

    def configure(self, params: PostureParams) -> None:
        old = getattr(self, '_filter', None)
        self.params = params
        self._filter = LowPass(params.filter_time_constant)
        if old is not None:
            self._filter.value = old.value
        self.reach = Reach(self.model, self._stance, params.reach_margin)

    def set_command(self, pose: BodyPose) -> str | None:
        """The operator's offset; None if accepted, else why not. Clamped before use to what the
        legs reach (the pose nearest it on the way from neutral): z = -10 m or x = 10 m is the
        farthest reachable pose in that direction, and ``command_limited`` says so."""
        if not pose.is_finite():
            return 'body_pose_cmd with non-finite values ignored'
        self.command, self.command_limited = self.reach.farthest(BodyPose(), pose)
        return None

    def update_attitude(self, roll: float, pitch: float, dt: float) -> str | None:
        """One inclinometer reading (rad); ``dt`` since the previous one."""
        if not (math.isfinite(roll) and math.isfinite(pitch)):
            return 'attitude is not finite'
        self._filter.update((roll, pitch), dt)
        self._attitude_age = 0.0
        return None

    @property
    def attitude(self) -> tuple[float, float] | None:
        v = self._filter.value
        return None if v is None else (float(v[0]), float(v[1]))

    def step(self, dt: float, hold: bool = False) -> PostureOutput:
        """One control cycle. ``hold``: the legs are not carrying the body in a posture (resting,
        rising, sitting): keep the correction, do not integrate what the legs cannot change.
        In plain floats (the operations of the vector form, component by component, in its order:
        the same values; ``_clip`` is np.clip's)."""
        p = self.params
        self._attitude_age += dt
        value = self._filter.value
        fresh = self._attitude_age <= p.imu_timeout and value is not None
        cmd = self.command
        c0, c1 = self.correction.tolist()
        if p.leveling and fresh and not hold:
            assert value is not None
            e0, e1 = value.tolist()
            e0, e1 = e0 - cmd.roll, e1 - cmd.pitch
            c0 = _clip(c0 - p.gain * e0 * dt, -p.max_tilt, p.max_tilt)
            c1 = _clip(c1 - p.gain * e1 * dt, -p.max_tilt, p.max_tilt)
        elif not p.leveling:                                             # fade out
            c0 = c0 - _clip(c0, -p.max_rate * dt, p.max_rate * dt)
            c1 = c1 - _clip(c1, -p.max_rate * dt, p.max_rate * dt)
        wanted = BodyPose(cmd.x, cmd.y, cmd.z, cmd.roll + c0, cmd.pitch + c1, cmd.yaw)
        out, limited = self.reach.farthest(self.output, self._rate_limited(wanted, dt))
        # the correction is what the output holds: where the rate limit or the legs stopped it,
        # it stops too (no wind-up)
        c0 = _clip(out.roll - cmd.roll, -p.max_tilt, p.max_tilt)
        c1 = _clip(out.pitch - cmd.pitch, -p.max_tilt, p.max_tilt)
        self.correction = np.array([c0, c1])
        self.output = out
        self.limited = limited
        return PostureOutput(out, limited, (float(c0), float(c1)), wanted, self.attitude, fresh)

    def _rate_limited(self, wanted: BodyPose, dt: float) -> BodyPose:
        """The pose a step from the last output towards ``wanted``: at most ``max_linear_rate`` *
        dt in each of x, y, z and ``max_rate`` * dt in each angle."""
        p = self.params
        lin, ang = p.max_linear_rate * dt, p.max_rate * dt
        cur = self.output.as_tuple()
        limits = (lin, lin, lin, ang, ang, ang)
        return BodyPose(*[o + _clip(w - o, -m, m) for o, w, m in zip(cur, wanted.as_tuple(), limits)])


def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip(x, lo, hi) of one float (the same value: NaN and the sign of zero as numpy has them)."""
    if x != x:
        return x
    x = x if x > lo else lo
    return x if x < hi else hi


# ---- the body follows the ground (issue 12) ----
#: m: support feet within this of the gait's ground height are on it (the plane is the nominal
#: ground, the follow pose neutral: on flat ground, and for a blind gait anywhere, a no-op)
FOLLOW_DEADBAND = 1e-4
#: rad / m: bounds of the follow pose (the reachable-step search scales it further if the legs
#: cannot hold it)
FOLLOW_MAX_TILT = 0.35
FOLLOW_MAX_HEIGHT = 0.06


def supporting(modes: np.ndarray, footing: Footing | None = None) -> np.ndarray:
    """The supporting legs (6,) bool: the legs in stance, and of them only those whose foot
    touches where the foot contacts are measured (``footing`` not blind)."""
    support = np.asarray(modes) == STANCE
    if footing is not None and footing.contact is not None:
        support = support & np.asarray(footing.contact, dtype=bool)
    return support


def support_plane(feet: np.ndarray, support: np.ndarray) -> tuple[float, float, float] | None:
    """The least-squares plane z = c + a x + b y through the supporting feet (neutral frame);
    (c, a, b), or None with fewer than three feet or feet on one line."""
    pts = np.asarray(feet, dtype=float)[np.asarray(support, dtype=bool)]
    if len(pts) < 3:
        return None
    A = np.column_stack([np.ones(len(pts)), pts[:, 0], pts[:, 1]])
    sol, _, rank, _ = np.linalg.lstsq(A, pts[:, 2], rcond=None)
    if rank < 3:
        return None
    return float(sol[0]), float(sol[1]), float(sol[2])


def follow_target(feet: np.ndarray, support: np.ndarray, ground_z: float, attitude: bool = True) -> BodyPose:
    """The body posture that keeps the body at its standing height above, and parallel to, the
    plane of the supporting feet (issue 12: the body follows the ground): z = the plane's height
    under the body centre above ``ground_z`` (the gait's nominal ground), roll and pitch the
    plane's (its normal becomes the body's z axis). NEUTRAL when every supporting foot is within
    ``FOLLOW_DEADBAND`` of ``ground_z`` -- flat ground, or a blind gait, whose stance feet are all
    at the nominal ground -- or when the feet give no plane. ``attitude`` False: the height only
    (the body kept level in the neutral frame)."""
    feet = np.asarray(feet, dtype=float)
    support = np.asarray(support, dtype=bool)
    # plain floats for the common case (six feet, on the nominal ground): no numpy call's overhead
    off = [abs(z - ground_z) for z, on in zip(feet[:, 2].tolist(), support.tolist()) if on]
    if not off or max(off) <= FOLLOW_DEADBAND:
        return NEUTRAL
    plane = support_plane(feet, support)
    if plane is None:
        return NEUTRAL
    c, a, b = plane
    norm = math.sqrt(1.0 + a * a + b * b)
    # body z axis = the plane's normal (-a, -b, 1)/norm: R = Ry(pitch) Rx(roll) has z axis
    # (cos r sin p, -sin r, cos r cos p)
    roll = float(np.clip(math.asin(b / norm), -FOLLOW_MAX_TILT, FOLLOW_MAX_TILT))
    pitch = float(np.clip(-math.atan(a), -FOLLOW_MAX_TILT, FOLLOW_MAX_TILT))
    z = float(np.clip(c - ground_z, -FOLLOW_MAX_HEIGHT, FOLLOW_MAX_HEIGHT))
    return BodyPose(0.0, 0.0, z, roll, pitch, 0.0) if attitude else BodyPose(0.0, 0.0, z, 0.0, 0.0, 0.0)


class GroundFollower:
    """The follow pose, rate limited (``update`` once per cycle), and the walking posture: the
    operator's (or the posture controller's levelling) posture applied in the frame of the
    followed ground, ``follow.compose(posture)``; on flat ground exactly ``posture``. Used by the
    gait controller's core (``Controller``) and the walk runner (``run_walk(follow_ground=True)``).

    The posture controller's levelling acts on the body's measured attitude, so with both on the
    body ends level (the levelling integrates away the plane's tilt; its height still follows the
    plane); without levelling the body is parallel to the supporting feet."""

    def __init__(self, linear_speed: float = 0.05, angular_speed: float = 0.5, attitude: bool = True):
        self.linear_speed = linear_speed          # m/s
        self.angular_speed = angular_speed        # rad/s
        self.attitude = attitude                  # follow the plane's attitude too (else height only)
        self.pose = BodyPose()                    # the follow pose now
        self.target = BodyPose()

    def update(self, feet: np.ndarray, support: np.ndarray, ground_z: float, dt: float,
               enabled: bool = True) -> BodyPose:
        """One cycle: move the follow pose towards the plane of ``feet[support]`` (towards
        neutral when not ``enabled``)."""
        self.target = follow_target(feet, support, ground_z, self.attitude) if enabled else NEUTRAL
        if self.pose is not self.target and self.pose != self.target:
            self.pose = follow_pose(self.pose, self.target, self.linear_speed * dt, self.angular_speed * dt)
        return self.pose

    def posture(self, posture: BodyPose) -> BodyPose:
        """``posture`` applied on top of the follow pose (itself when that is neutral)."""
        return posture if self.pose.is_neutral else self.pose.compose(posture)

    def reset(self) -> None:
        self.pose = self.target = BodyPose()
