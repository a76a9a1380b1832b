"""The gait controller's core, without ROS: commands in, 18 joint angles out, once per cycle.

    ctl = Controller(ControllerConfig(gait='tripod', rate_hz=50.0))
    ctl.request_stand()
    ctl.set_cmd_vel(0.1, 0.0, 0.0, now)        # m/s, m/s, rad/s in base_link
    out = ctl.tick(now)                        # out.angles (6, 3) rad, always inside Table 1

States (``GaitState.state``):

    resting --stand--> rising --(stand_time)--> standing <--> walking
       ^                                            |  \\--home--> homing --> standing
       \\------------- sitting <--(stand_time)-- sit (after the walk stopped and the legs homed)

* resting: the body down, as after power-on (the first pose ever sent: the SSC-32's first move
  snaps to it); rising/sitting move the body between that pose and standing over fixed feet,
  smoothly (a cosine ramp over ``stand_time``), the posture fading in and out with it.
* walking: cmd_vel, ramped within ``max_linear_accel`` / ``max_angular_accel`` and clamped to the
  maxima, becomes a ``BodyStep`` per cycle of velocity / rate_hz, capped so no foot travels more
  than ``step_length`` per cycle (the thesis' differential leg motion, 5.2.1) nor faster than the
  gait can swing. The gait (``tigerbug.gait.make_gait``) moves the feet in the neutral body frame;
  the posture (``tigerbug.body.BodyPose`` from `body_pose`, rate limited) goes on top (5.2.1:
  walking with the body rotated about any axis), then the closed-form IK.
* If a foot would leave its reachable workspace, the cycle's step and posture change are scaled
  down (bisection) until every foot is reachable; if nothing works the previous pose is held. So
  the angles are always inside the limits and always exactly what the feet need.
* No cmd_vel for ``cmd_vel_timeout`` s: the target velocity is zero, the walk decelerates, the
  legs in the air finish their swing and the robot stands.
* Gait switch at any time (``set_gait``): the new gait is built from the current feet and modes.
* ``request_home``: stop walking, then step the legs (one tripod at a time) back to home.
* Restrictedness (``GaitState.restrictedness``): the free gait's own (its joint angles under the
  posture the controller hands it, ``posture``); for a gait that reports none (the fixed gaits),
  Eq. 13 of the joint angles commanded, computed here with the same table and smoothing.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .body import BodyPose
from .gait import gait_names, make_gait
from .gait.base import STANCE, SWING, BodyStep, GaitOutput, GaitParams, stability_margin
from .gait.swing import swing_point
from .kinematics import inverse_kinematics
from .model import LEG_COUNT, TIGERBUG, RobotModel
from .restrictedness import LegReadings, Restrictedness
from .workspace import (STANDING_HEIGHT, check_gait_envelope, check_rise_path, home_feet,
                        largest_fraction, resting_feet)

STATES = ('resting', 'rising', 'standing', 'walking', 'sitting', 'homing')
_TRIPODS = ((0, 2, 4), (1, 3, 5))
_NEUTRAL = BodyPose()


@dataclass
class ControllerConfig:
    """Everything the controller is configured with (the node's parameters of the same names)."""
    gait: str = 'tripod'
    rate_hz: float = 50.0
    cmd_vel_timeout: float = 0.5            # s
    max_linear_speed: float = 0.15          # m/s
    max_angular_speed: float = 0.6          # rad/s
    max_linear_accel: float = 0.3           # m/s^2
    max_angular_accel: float = 1.5          # rad/s^2
    stand_time: float = 2.0                 # s, resting <-> standing
    standing_height: float = STANDING_HEIGHT   # m, feet below base_link when standing
    resting_height: float = 0.04            # m, feet below base_link when resting (body down)
    min_swing_time: float = 0.25            # s, fastest swing of a fixed gait
    max_swing_time: float = 0.8             # s, slowest swing (a slow walk takes shorter strides)
    posture_linear_speed: float = 0.05      # m/s, how fast the applied posture follows body_pose
    posture_angular_speed: float = 0.5      # rad/s
    max_joint_speed: float = math.radians(545.5)   # rad/s: RS-1270 at 7.4 V (2.2.2); never exceeded
    gait_params: GaitParams = field(default_factory=GaitParams)

    def effective_gait_params(self) -> GaitParams:
        """The gait parameters with the swing-time bounds in cycles of this rate."""
        return replace(self.gait_params,
                       min_swing_cycles=max(1.0, self.min_swing_time * self.rate_hz),
                       max_swing_cycles=max(1.0, self.max_swing_time * self.rate_hz))


def validate_config(cfg: ControllerConfig, model: RobotModel = TIGERBUG) -> str | None:
    """None if the configuration is usable, else the reason (for a rejected parameter change)."""
    p = cfg.gait_params
    if cfg.gait not in gait_names():
        return f"unknown gait {cfg.gait!r}; known: {', '.join(gait_names())}"
    if cfg.min_swing_time >= cfg.max_swing_time:
        return (f'min_swing_time {cfg.min_swing_time} s must be below max_swing_time '
                f'{cfg.max_swing_time} s')
    if p.step_length > p.stride_length:
        return f'step_length {p.step_length} m per cycle exceeds stride_length {p.stride_length} m'
    reason = check_rise_path(cfg.resting_height, cfg.standing_height, model)
    if reason:
        return reason
    return check_gait_envelope(p.stride_length, p.foot_height, cfg.standing_height, model)


@dataclass
class ControlOutput:
    """One cycle of the controller."""
    angles: np.ndarray              # (6, 3) servo angles, rad, inside the Table 1 limits
    feet: np.ndarray                # (6, 3) feet in the neutral body frame
    feet_body: np.ndarray           # (6, 3) feet in base_link (after the posture)
    modes: np.ndarray               # (6,) STANCE / SWING
    state: str
    gait: str
    pattern: str
    cycle: int
    converged_cycle: int
    phase: np.ndarray               # (6,) leg phase 0..1 (NaN where not defined)
    restrictedness: np.ndarray      # (6,)
    stability_margin: float         # m
    velocity: tuple[float, float, float]   # vx, vy, wz applied this cycle
    scale: float = 1.0              # fraction of the cycle's step/posture change applied (1 = all)
    held: bool = False              # nothing reachable: the previous pose was held
    posture: BodyPose = _NEUTRAL    # base_link's pose in the neutral body frame (feet_body = posture.feet_in_body(feet))


def _smooth(u: float) -> float:
    """Cosine ramp 0..1 with zero slope at both ends."""
    u = min(max(u, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * u)


def _blend_pose(a: BodyPose, b: BodyPose, w: float) -> BodyPose:
    return BodyPose(*(av + (bv - av) * w for av, bv in zip(_pose_vec(a), _pose_vec(b))))


def _pose_vec(p: BodyPose) -> tuple[float, ...]:
    return (p.x, p.y, p.z, p.roll, p.pitch, p.yaw)


class Controller:
    """See the module docstring."""

    def __init__(self, config: ControllerConfig | None = None, model: RobotModel = TIGERBUG):
        self.model = model
        self.config = config or ControllerConfig()
        reason = validate_config(self.config, model)
        if reason:
            raise ValueError(reason)
        self.state = 'resting'
        self._gait_name = self.config.gait
        self._lift = 0.0                            # 0 resting .. 1 standing
        self._cmd = (0.0, 0.0, 0.0)
        self._cmd_time = -math.inf
        self._v = np.zeros(3)                       # commanded vx, vy, wz after ramps and caps
        self._v_moved = np.zeros(3)                 # what the body did (after workspace scaling)
        self._alpha = 1.0                           # fraction of the step applied last cycle
        self._posture_target = BodyPose()
        self._posture = BodyPose()                  # rate limited, applied when standing
        self._applied_pose = BodyPose()             # what the last output used (weighted)
        self._pending: list[str] = []               # 'home', 'sit' after the walk stopped
        self._gait = None
        self._homing: dict | None = None
        self._rest_feet = resting_feet(self.config.resting_height, model)
        self._stand_feet = home_feet(model, -self.config.standing_height)
        self._feet = self._rest_feet.copy()
        self._modes = np.zeros(LEG_COUNT, dtype=np.uint8)
        self._height_offset = 0.0                   # standing_height changes while standing
        ik = inverse_kinematics(self._rest_feet, model)
        self._angles = ik.angles
        self._last_out: ControlOutput | None = None
        self._home0 = home_feet(model, 0.0)
        # Eq. 13 for gaits that report no restrictedness (the fixed gaits): the free gait's table
        self._restrictedness = Restrictedness(smoothing=self.config.gait_params.smoothing, model=model)

    # ---- inputs ----
    def configure(self, config: ControllerConfig) -> None:
        """New configuration, effective from the next cycle (raises ValueError if invalid)."""
        reason = validate_config(config, self.model)
        if reason:
            raise ValueError(reason)
        old = self.config
        self.config = config
        self._restrictedness.smoothing = config.gait_params.smoothing
        self._rest_feet = resting_feet(config.resting_height, self.model)
        if self._gait is not None:
            self._gait.set_params(config.effective_gait_params())
        if config.gait != old.gait:
            self.set_gait(config.gait)

    def set_cmd_vel(self, vx: float, vy: float, wz: float, now: float) -> str | None:
        """A velocity command (m/s, m/s, rad/s, base_link) received at ``now`` (s, monotonic).
        Returns None if accepted, else why it was ignored (non-finite values ignore it whole).
        Values beyond the maxima are clamped (the linear speed as a vector, keeping direction)."""
        vals = (vx, vy, wz)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals):
            return f'cmd_vel with non-finite values {vals} ignored'
        cfg = self.config
        speed = math.hypot(vx, vy)
        if speed > cfg.max_linear_speed:
            k = cfg.max_linear_speed / speed
            vx, vy = vx * k, vy * k
        wz = min(max(wz, -cfg.max_angular_speed), cfg.max_angular_speed)
        self._cmd = (float(vx), float(vy), float(wz))
        self._cmd_time = now
        return None

    def set_body_pose(self, pose: BodyPose) -> str | None:
        """The posture to walk with (from `body_pose`); None if accepted, else why not."""
        if not pose.is_finite():
            return 'body_pose with non-finite values ignored'
        self._posture_target = pose
        return None

    def set_gait(self, name: str) -> str | None:
        """Switch gait now (mid-walk too), from the current feet and modes. None or the reason."""
        if name not in gait_names():
            return f"unknown gait {name!r}; known: {', '.join(gait_names())}"
        self._gait_name = name
        self.config = replace(self.config, gait=name)
        if self._gait is not None and self._gait.name != name:
            self._gait = self._build_gait(self._gait.feet, self._gait.modes)
        return None

    def request_stand(self) -> str:
        if self.state in ('resting', 'sitting'):
            if self.state == 'sitting':     # rise back from where the body is
                self._stand_feet = home_feet(self.model, -self.config.standing_height)
            self.state = 'rising'
            self._pending = [p for p in self._pending if p != 'sit']
            return 'rising'
        if 'sit' in self._pending:
            self._pending.remove('sit')
            return 'sit cancelled, standing'
        return f'already {self.state}'

    def request_sit(self) -> str:
        if self.state == 'resting':
            return 'already resting'
        if self.state == 'rising':
            self.state = 'sitting'
            return 'sitting'
        if self.state == 'sitting':
            return 'already sitting'
        if 'sit' not in self._pending:
            self._pending.append('sit')
        return 'stopping, homing the legs, then sitting'

    def request_home(self) -> tuple[bool, str]:
        if self.state in ('resting', 'rising', 'sitting'):
            return False, f'cannot home while {self.state}: stand first'
        if self.state == 'homing' or 'home' in self._pending:
            return True, 'already homing'
        self._pending.append('home')
        return True, 'stopping, then stepping the legs home'

    # ---- queries ----
    @property
    def gait(self):
        return self._gait

    @property
    def gait_name(self) -> str:
        return self._gait_name

    @property
    def angles(self) -> np.ndarray:
        return self._angles.copy()

    def resting_angles(self) -> np.ndarray:
        return inverse_kinematics(self._rest_feet, self.model).angles

    # ---- one cycle ----
    def tick(self, now: float) -> ControlOutput:
        cfg = self.config
        dt = 1.0 / cfg.rate_hz
        self._follow_posture(dt)
        if self.state == 'resting':
            return self._emit_resting()
        if self.state in ('rising', 'sitting'):
            return self._tick_rise_sit(dt)
        if self.state == 'homing':
            return self._tick_homing()
        return self._tick_walk(now, dt)

    # ---- states ----
    def _tick_rise_sit(self, dt: float) -> ControlOutput:
        cfg = self.config
        rate = (dt / cfg.stand_time) * (1.0 if self.state == 'rising' else -1.0)
        stand = self._stand_feet if self.state == 'sitting' else home_feet(self.model, -cfg.standing_height)
        last = self._applied_pose

        def candidate(frac: float):
            lift = min(1.0, max(0.0, self._lift + rate * frac))
            w = _smooth(lift)
            feet = self._rest_feet + (stand - self._rest_feet) * w
            pose = _blend_pose(last, self._applied_pose_for(w), frac)
            fb = pose.feet_in_body(feet)
            return (lift, feet, pose, fb), inverse_kinematics(fb, self.model)

        frac, ((lift, feet, pose, fb), ik) = self._solve(candidate)
        if ik is None:
            return self._hold()
        self._lift = lift
        self._applied_pose = replace(pose, z=pose.z - self._height_offset)
        gout = GaitOutput(feet, self._modes_all(STANCE), np.zeros(LEG_COUNT), np.full(LEG_COUNT, np.nan))
        out = self._finish(feet, fb, ik.angles, gout, pose, frac)
        if self.state == 'rising' and self._lift >= 1.0:
            self.state = 'standing'
            self._height_offset = 0.0
            self._v[:] = 0.0
            self._v_moved[:] = 0.0
            self._gait = self._build_gait(stand, self._modes_all(STANCE), ground_z=-cfg.standing_height)
        elif self.state == 'sitting' and self._lift <= 0.0:
            self.state = 'resting'
            self._gait = None
        return out

    def _solve(self, candidate):
        """Largest fraction f in [0, 1] of this cycle's change for which ``candidate(f)`` ->
        (payload, IKResult) is reachable and no joint moves faster than max_joint_speed.
        Returns (f, (payload, ik)), with ik None when not even f = 0 is acceptable."""
        cache: dict[float, tuple] = {}

        def ok(f: float) -> bool:
            if f not in cache:
                cache[f] = candidate(f)
            return self._acceptable(cache[f][1])

        if ok(1.0):
            return 1.0, cache[1.0]
        if not ok(0.0):             # only if the last output itself was off: hold it
            return 0.0, (cache[0.0][0], None)
        f = largest_fraction(ok)
        ok(f)
        return f, cache[f]

    def _acceptable(self, ik) -> bool:
        """Every foot reached exactly, no joint faster than the servos can follow."""
        if not np.all(ik.reachable):
            return False
        limit = self.config.max_joint_speed / self.config.rate_hz
        return bool(np.max(np.abs(ik.angles - self._angles)) <= limit + 1e-12)

    def _tick_walk(self, now: float, dt: float) -> ControlOutput:
        cfg = self.config
        gait = self._gait
        fresh = now - self._cmd_time <= cfg.cmd_vel_timeout
        target = np.array(self._cmd if (fresh and not self._pending) else (0.0, 0.0, 0.0))
        v = self._ramp(target, dt)
        step = self._cap(BodyStep(v[0] * dt, v[1] * dt, v[2] * dt))
        # standing_height changed while standing: move the body there at the posture speed
        goal = cfg.standing_height + gait.ground_z
        dz = cfg.posture_linear_speed * dt
        height = self._height_offset + min(max(goal - self._height_offset, -dz), dz)
        # The gait's transition gets each attempt's pose: the same pose the IK below uses, so a
        # gait's restrictedness (the free gait's) is that of the angles commanded.

        def attempt(a_step: float, a_pose: float, commanded: BodyStep = step):
            bs = BodyStep(step.dx * a_step, step.dy * a_step, step.dyaw * a_step)
            pose = _blend_pose(self._applied_pose, self._posture, a_pose)
            pose = replace(pose, z=pose.z + self._height_offset + (height - self._height_offset) * a_pose)
            trial = gait.transition(bs, commanded, None if pose == _NEUTRAL else pose)  # None: cheaper
            feet_body = pose.feet_in_body(trial.output.feet)
            ik = inverse_kinematics(feet_body, self.model)
            return bs, trial, pose, feet_body, ik

        cache: dict[tuple[float, float], tuple] = {}

        def ok(a_step: float, a_pose: float) -> bool:
            key = (a_step, a_pose)
            if key not in cache:
                cache[key] = attempt(a_step, a_pose)
            return self._acceptable(cache[key][4])

        # Everything this cycle asks for; else the walk first (posture held), then the posture.
        # After a scale-down the step recovers within the acceleration limits.
        a_max = min(1.0, self._alpha + self._alpha_recovery(v, dt))
        if ok(a_max, 1.0):
            key = (a_max, 1.0)
        elif ok(0.0, 0.0):
            a_step = a_max * largest_fraction(lambda a: ok(a * a_max, 0.0))
            a_pose = largest_fraction(lambda a: ok(a_step, a))
            key = (a_step, a_pose)
            ok(*key)
        else:
            # last resort: the body and posture still, the swings at their slowest
            key = (0.0, 0.0, 'slow')
            cache[key] = attempt(0.0, 0.0, BodyStep())
            if not self._acceptable(cache[key][4]):
                out = self._hold()
                self._v[:] = 0.0
                self._alpha = 0.0
                return out
        alpha = min(key[:2])
        bs, trial, pose, feet_body, ik = cache[key]
        gout = gait.commit(trial)
        if not gait.reports_restrictedness:           # the fixed gaits
            gout = replace(gout, restrictedness=self._commanded_restrictedness(gout, ik.angles))
        a_pose = key[1]
        moved = gait.body_moved
        self._v = np.array([step.dx, step.dy, step.dyaw]) / dt        # ramp state: the commanded
        self._v_moved = np.array([moved.dx, moved.dy, moved.dyaw]) / dt
        self._alpha = key[0] if not step.is_zero() else 1.0
        self._height_offset += (height - self._height_offset) * a_pose
        self._applied_pose = replace(pose, z=pose.z - self._height_offset)
        swinging = bool(np.any(gout.modes == SWING))
        moving = not moved.is_zero() or not step.is_zero()
        self.state = 'walking' if (swinging or moving or gait.walking) else 'standing'
        out = self._finish(gout.feet, feet_body, ik.angles, gout, pose, alpha)
        if self.state == 'standing' and self._pending:
            self._start_pending()
        return out

    def _tick_homing(self) -> ControlOutput:
        h = self._homing
        ground = self._gait.ground_z
        group = h['groups'][h['index']] if h['index'] < len(h['groups']) else ()
        last = self._applied_pose

        def candidate(frac: float):
            feet = h['feet'].copy()
            modes = self._modes_all(STANCE)
            progress = h['progress']
            if group:
                progress = min(1.0, progress + frac / h['cycles'])
                idx = list(group)
                feet[idx] = swing_point(h['start'][idx], h['home'][idx], np.full(len(idx), progress),
                                        self.config.gait_params.foot_height, ground)
                modes[idx] = SWING if progress < 1.0 else STANCE
            pose = _blend_pose(last, self._applied_pose_for(1.0), frac)
            fb = pose.feet_in_body(feet)
            return (progress, feet, modes, pose, fb), inverse_kinematics(fb, self.model)

        frac, ((progress, feet, modes, pose, fb), ik) = self._solve(candidate)
        if ik is None:
            return self._hold()
        h['progress'] = progress
        h['feet'] = feet
        self._applied_pose = replace(pose, z=pose.z - self._height_offset)
        gout = GaitOutput(feet, modes, np.zeros(LEG_COUNT), np.full(LEG_COUNT, np.nan))
        out = self._finish(feet, fb, ik.angles, gout, pose, frac)
        if group and h['progress'] >= 1.0:
            h['index'] += 1
            h['progress'] = 0.0
            h['start'] = feet.copy()
        if h['index'] >= len(h['groups']):
            self._homing = None
            self._gait = self._build_gait(h['home'], self._modes_all(STANCE), ground_z=ground)
            self.state = 'standing'
            self._pending = [p for p in self._pending if p != 'home']
            if 'sit' in self._pending:
                self._pending.remove('sit')
                self._begin_sit()
        return out

    def _start_pending(self) -> None:
        """The walk has stopped: home the legs (for 'home' and before sitting), then sit."""
        gait = self._gait
        home = home_feet(self.model, gait.ground_z)
        feet = gait.feet
        off = np.hypot(*(feet[:, :2] - home[:, :2]).T) > 1e-3
        needs = off | (np.abs(feet[:, 2] - home[:, 2]) > 1e-4)
        if 'home' in self._pending or ('sit' in self._pending and np.any(needs)):
            groups = [tuple(k for k in t if needs[k]) for t in _TRIPODS]
            groups = [g for g in groups if g]
            cycles = max(1.0, 0.5 * (self.config.min_swing_time + self.config.max_swing_time)
                         * self.config.rate_hz)
            self._homing = dict(groups=groups, index=0, progress=0.0, cycles=cycles, start=feet.copy(),
                                feet=feet.copy(), home=home)
            self.state = 'homing'
            return
        if 'sit' in self._pending:
            self._pending.remove('sit')
            self._begin_sit()

    def _begin_sit(self) -> None:
        """Lower the body from where it stands now (feet at home) to the resting pose."""
        ground = self._gait.ground_z if self._gait is not None else -self.config.standing_height
        self._stand_feet = home_feet(self.model, ground - self._height_offset)
        self.state = 'sitting'
        self._lift = 1.0
        self._height_offset = 0.0
        self._gait = None

    # ---- helpers ----
    def _build_gait(self, feet, modes, ground_z: float | None = None):
        if ground_z is None and self._gait is not None:
            ground_z = self._gait.ground_z
        return make_gait(self._gait_name, feet, modes, self.config.effective_gait_params(), self.model,
                         ground_z=ground_z)

    @staticmethod
    def _modes_all(mode: int) -> np.ndarray:
        return np.full(LEG_COUNT, mode, dtype=np.uint8)

    def _ramp(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Velocity one cycle closer to ``target`` within the acceleration limits."""
        cfg = self.config
        v = self._v.copy()
        dl = target[:2] - v[:2]
        n = math.hypot(*dl)
        lim = cfg.max_linear_accel * dt
        v[:2] = target[:2] if n <= lim else v[:2] + dl * (lim / n)
        da = target[2] - v[2]
        lim = cfg.max_angular_accel * dt
        v[2] = target[2] if abs(da) <= lim else v[2] + math.copysign(lim, da)
        return v

    def _alpha_recovery(self, v: np.ndarray, dt: float) -> float:
        """How much the step fraction may grow in one cycle without exceeding the accelerations."""
        cfg = self.config
        speed, turn = math.hypot(v[0], v[1]), abs(v[2])
        r = math.inf
        if speed > 1e-9:
            r = min(r, cfg.max_linear_accel * dt / speed)
        if turn > 1e-9:
            r = min(r, cfg.max_angular_accel * dt / turn)
        return r

    def _cap(self, step: BodyStep) -> BodyStep:
        """Cap the step so no foot (at home or where it stands) travels more than step_length
        per cycle, nor faster than the gait can swing (the whole step is scaled: the turning
        radius stays)."""
        if step.is_zero():
            return step
        gait = self._gait
        cap = min(self.config.gait_params.step_length, gait.max_travel_per_cycle())
        pts = np.vstack([self._home0, gait.feet]) if gait is not None else self._home0

        def travel(bs: BodyStep) -> float:
            moved = bs.ground_motion(pts) - pts
            return float(np.max(np.hypot(moved[:, 0], moved[:, 1])))

        t = travel(step)
        for _ in range(3):          # travel is not quite linear in a scaled step (the rotation)
            if t <= cap or t <= 0.0:
                break
            k = cap / t * (1.0 - 1e-12)
            step = BodyStep(step.dx * k, step.dy * k, step.dyaw * k)
            t = travel(step)
        return step

    def _commanded_restrictedness(self, gout: GaitOutput, angles: np.ndarray) -> np.ndarray:
        """Each leg's total R (Eq. 13, the free gait's table and smoothing) of the joint angles
        commanded this cycle; the neighbour distance that counts is the one each foot moved
        towards since the last cycle (4.4). ~35 us: the angles are the IK's, not computed again."""
        motion = gout.feet - self._feet
        return self._restrictedness.evaluate(LegReadings(gout.feet, angles, motion, gout.modes)).total

    def _follow_posture(self, dt: float) -> None:
        """Move the applied posture towards body_pose at the posture speed limits."""
        cfg = self.config
        cur, tgt = _pose_vec(self._posture), _pose_vec(self._posture_target)
        lin, ang = cfg.posture_linear_speed * dt, cfg.posture_angular_speed * dt
        d = np.array(tgt) - np.array(cur)
        n_lin = float(np.linalg.norm(d[:3]))
        if n_lin > lin:
            d[:3] *= lin / n_lin
        n_ang = float(np.linalg.norm(d[3:]))
        if n_ang > ang:
            d[3:] *= ang / n_ang
        self._posture = BodyPose(*(np.array(cur) + d))

    def _applied_pose_for(self, weight: float) -> BodyPose:
        p = _blend_pose(BodyPose(), self._posture, weight)
        return replace(p, z=p.z + self._height_offset)

    def _emit_resting(self) -> ControlOutput:
        """The resting pose: body down on the ground, no posture."""
        feet = self._rest_feet
        ik = inverse_kinematics(feet, self.model)
        self._applied_pose = BodyPose()
        gout = GaitOutput(feet, self._modes_all(STANCE), np.zeros(LEG_COUNT), np.full(LEG_COUNT, np.nan))
        return self._finish(feet, feet, ik.angles, gout, BodyPose(), 1.0)

    def _finish(self, feet, feet_body, angles, gout: GaitOutput, pose: BodyPose, alpha: float) -> ControlOutput:
        self._angles = angles
        self._feet = feet
        self._modes = gout.modes.copy()
        gait = self._gait
        walking = self.state == 'walking'
        out = ControlOutput(
            angles=angles.copy(), feet=feet.copy(), feet_body=feet_body.copy(), modes=gout.modes.copy(),
            state=self.state, gait=self._gait_name,
            pattern=gait.pattern_name if walking and gait is not None else '',
            cycle=gait.cycle if gait is not None else 0,
            converged_cycle=gait.converged_cycle if gait is not None else 0,
            phase=np.asarray(gout.phase, dtype=float).copy(),
            restrictedness=np.asarray(gout.restrictedness, dtype=float).copy(),
            stability_margin=stability_margin(feet, gout.modes, (pose.x, pose.y)),
            velocity=(float(self._v_moved[0]), float(self._v_moved[1]), float(self._v_moved[2]))
            if gait is not None else (0.0, 0.0, 0.0),
            scale=alpha, posture=pose)
        self._last_out = out
        return out

    def _hold(self) -> ControlOutput:
        """Nothing reachable this cycle: repeat the last output (no motion at all)."""
        last = self._last_out
        if last is None:
            ik = inverse_kinematics(self._rest_feet, self.model)
            gout = GaitOutput(self._rest_feet, self._modes_all(STANCE))
            last = self._finish(self._rest_feet, self._rest_feet, ik.angles, gout, BodyPose(), 0.0)
        out = replace(last, held=True, scale=0.0, state=self.state)
        self._last_out = out
        return out


__all__ = ['Controller', 'ControllerConfig', 'ControlOutput', 'STATES', 'validate_config']
