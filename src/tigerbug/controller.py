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
* The body follows the ground (``follow_ground``, issue 12): its height and attitude track the
  plane of the supporting feet (the commanded stance feet; ``tigerbug.posture.GroundFollower``) at
  the posture speeds, the posture from `body_pose` (the posture controller's levelling) on top. A
  blind gait's stance feet are all at the nominal ground, so there (and on flat ground) it changes
  nothing.
* If a foot would leave its reachable workspace, the cycle's step and posture change are scaled
  down (bisection) until every foot is reachable; if nothing works the previous pose is held. So
  the angles are always inside the limits and always exactly what the feet need.
* No cmd_vel for ``cmd_vel_timeout`` s: the target velocity is zero, the walk decelerates, the
  legs in the air finish their swing and the robot stands.
* Gait switch at any time (``set_gait``): the new gait is built from the current feet and modes.
* The lift rule (issue 18 point 4): a leg lifts only once both neighbours' touchdown is complete
  (``tigerbug.control.touchdown``): by foot contact (``set_foot_contacts``, while fresh and
  ``use_foot_contacts``), else ``touchdown_margin`` s after the servos, at ``max_joint_speed``,
  reach the commanded pose. Every gait gets it as a ``Footing`` in its ``transition``.
* ``request_home``: stop walking, then step the legs (one tripod at a time) back to home.
* Servo power (``set_power``, the driver's `servo_power`): relaxed -> sit down to resting (the
  driver has sat the robot down itself; a false 'relaxed' only sits it down), and it rises again
  when the servos are powered; while the servos are relaxed or the
  driver cannot reach the board a stand request waits, and a rise pauses.
* A restarted controller (``resume_from``, the robot's last commanded joint angles) starts from
  that pose, never with a jump: with the body up it steps the legs home one tripod at a time at the
  height the feet are at (then stands); with the body down it moves to the resting pose within
  ``max_joint_speed``.
* Restrictedness (``GaitState.restrictedness``): the free gait's own (its joint angles under the
  posture the controller hands it, ``posture``); for a gait that reports none (the fixed gaits),
  Eq. 13 of the joint angles commanded, computed here with the same table and smoothing.

The parts are in ``tigerbug.control``: the state machine (``states``), the limits (``limits``),
the reachable-step search returning an ``Attempt`` (``search``) and the homing plan (``homing``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from .body import NEUTRAL, BodyPose
from .config import parameter
from .control import (STATES, Attempt, HomingPlan, JointSpeedLimit, StateMachine, Touchdown, cap_step, follow_pose,
                      largest_acceptable, ramp_velocity, recovery_rate, search_walk)
from .control.homing import off_home
from .control.limits import FixedPoints
from .gait import gait_names, make_gait
from .gait.base import SWING, BodyStep, Footing, Gait, GaitParams, stability_margin
from .kinematics import IK_METHODS, foot_positions, inverse_kinematics, walk_ik
from .posture import GroundFollower, Reach, supporting
from .model import LEG_COUNT, TIGERBUG, RobotModel
from .restrictedness import Restrictedness
from .gait.envelope import check_gait_envelope
from .workspace import STANDING_HEIGHT, check_rise_path, home_feet, resting_feet

_NEUTRAL = NEUTRAL
_ZERO3 = (0.0, 0.0, 0.0)
_ZEROS = np.zeros(LEG_COUNT)
_NANS = np.full(LEG_COUNT, np.nan)
_ALL_STANCE = np.zeros(LEG_COUNT, dtype=np.uint8)
_NUMBER = (int, float)


@dataclass
class ControllerConfig:
    """Everything the controller is configured with (the node's parameters of the same names)."""
    gait: str = 'tripod'                    # a registered gait (tigerbug.gait.gait_names)
    rate_hz: float = parameter(50.0, 'control rate (Hz): joint_targets and gait_state per second',
                               min=1.0, max=200.0)
    cmd_vel_timeout: float = parameter(0.5, 's without cmd_vel before the walk stops', min=0.01, max=60.0)
    max_linear_speed: float = parameter(0.15, 'm/s, cmd_vel linear speed is clamped to it', min=0.0, max=1.0)
    max_angular_speed: float = parameter(0.6, 'rad/s, cmd_vel yaw rate is clamped to it', min=0.0, max=5.0)
    max_linear_accel: float = parameter(0.3, 'm/s^2, walk acceleration limit', min=0.01, max=10.0)
    max_angular_accel: float = parameter(1.5, 'rad/s^2, turn acceleration limit', min=0.01, max=50.0)
    stand_time: float = parameter(2.0, 's: resting <-> standing', min=0.1, max=30.0)
    standing_height: float = parameter(STANDING_HEIGHT, 'm: feet below base_link when standing',
                                       min=0.05, max=0.16)
    resting_height: float = parameter(0.04, 'm: feet below base_link when resting (body down)',
                                      min=0.03, max=0.15)
    # a slow walk takes shorter strides rather than swinging slower than max_swing_time
    min_swing_time: float = parameter(0.25, 's: fastest swing of a fixed gait', min=0.02, max=5.0)
    max_swing_time: float = parameter(0.8, 's: slowest swing of a fixed gait', min=0.05, max=10.0)
    posture_linear_speed: float = parameter(0.05, 'm/s: how fast the body follows body_pose', min=0.001, max=1.0)
    posture_angular_speed: float = parameter(0.5, 'rad/s: how fast the body follows body_pose', min=0.01, max=10.0)
    follow_ground: bool = parameter(True, 'the body follows the plane of the supporting feet (height and '
                                          'attitude, within reach; body_pose on top); a no-op while the '
                                          'stance feet are at the nominal ground (flat ground, blind gaits)')
    # RS-1270 at 7.4 V (2.2.2); never exceeded
    max_joint_speed: float = parameter(math.radians(545.5), 'rad/s: no joint target moves faster (RS-1270: 9.52)',
                                       min=0.5, max=50.0)
    # the walk's IK (tigerbug.kinematics.walk_ik, the walk runner's too); rising, sitting and
    # homing always use the closed form
    ik: str = parameter('closed', "walking IK: closed (closed form, exact) | differential (the thesis' "
                        'Eq. 8 from the angles last commanded, 3.2.4; its error accumulates, 3.3)',
                        choices=IK_METHODS)
    rehome_every: int = parameter(0, 'ik differential: the angles are re-homed from the closed form every '
                                  'this many gait cycles (3.3; 0: never, a singular Jacobian still does)',
                                  min=0, max=1000000)
    # the lift rule (issue 18 point 4): a leg lifts only once its neighbours' touchdown is complete
    # Off by default: over DDS a contact arrives cycles late and the lift rule waits for it (the
    # demo on the MuJoCo robot: 1.43 m and no periodic pattern with contacts, 1.82 m and a tripod
    # blind, same course); matched by stamp, 0.66-1.82 m, 0 falls, a tripod in 2 of 5 runs, against
    # 1.37-1.94 m and a tripod in 4 of 4 blind; the blind bound alone gave 0 falls in bench/hostile.py
    use_foot_contacts: bool = parameter(False, 'use foot_contacts (when they arrive) for touchdowns and in the free '
                                        'gait (off: blind, the lift rule bounds the servos\' lag)')
    foot_contacts_timeout: float = parameter(0.2, 's: foot contacts older than this are stale: blind until new ones',
                                             min=0.01, max=10.0)
    # stamped foot contacts (their header stamp: the time of the physics state they describe)
    # are matched to the command the state can already reflect (tigerbug.control.touchdown). Over
    # DDS on the virtual robot (tigerbug demo, 50 Hz) 0.02 s walked 0.66-1.82 m in 5 runs, 0.04 s
    # (the serial line and the whole 20 ms board move) 0.57 and 0.89 m (docs/free_gait.md)
    foot_contacts_latency: float = parameter(0.02, 's: stamped foot_contacts are of the newest joint targets '
                                             'stamped at least this long before them (the targets\' way to the '
                                             'servos and their move)', min=0.0, max=1.0)
    foot_contacts_max_age: float = parameter(0.3, 's: stamped foot_contacts that describe a state older than '
                                             'this before the last joint targets are ignored', min=0.01, max=10.0)
    touchdown_margin: float = parameter(0.02, 's: blind, a touchdown is complete this long after the servos reach '
                                        'it at max_joint_speed (their settling)', min=0.0, max=1.0)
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
    if cfg.ik not in IK_METHODS:
        return f"unknown ik {cfg.ik!r}; known: {', '.join(IK_METHODS)}"
    if isinstance(cfg.rehome_every, bool) or not isinstance(cfg.rehome_every, int) or cfg.rehome_every < 0:
        return f'rehome_every must be an integer >= 0, got {cfg.rehome_every!r}'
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


class Controller:
    """See the module docstring. One ``tick`` is one cycle: follow the posture, then the state's
    cycle (resting, rising/sitting, homing, standing/walking): the reachable-step search
    (``tigerbug.control.search``) within the limits (``tigerbug.control.limits``), then the
    output (``ControlOutput``)."""

    def __init__(self, config: ControllerConfig | None = None, model: RobotModel = TIGERBUG):
        self.model = model
        self.config = config or ControllerConfig()
        reason = validate_config(self.config, model)
        if reason:
            raise ValueError(reason)
        self.states = StateMachine()
        self._gait_name = self.config.gait
        self._lift = 0.0                            # 0 resting .. 1 standing
        self._cmd: tuple[float, float, float] = _ZERO3
        self._cmd_time = -math.inf
        self._v: tuple[float, float, float] = _ZERO3        # commanded vx, vy, wz after ramps, caps
        self._v_moved: tuple[float, float, float] = _ZERO3  # what the body did (after the search)
        self._alpha = 1.0                           # fraction of the step applied last cycle
        self._posture_target = NEUTRAL
        self._posture = NEUTRAL                     # rate limited, applied when standing
        self._applied_pose = NEUTRAL                # what the last output used (weighted)
        # the body follows the plane of the supporting feet (issue 12), at the posture speeds
        self._follow = GroundFollower(self.config.posture_linear_speed, self.config.posture_angular_speed)
        self._gait: Gait | None = None
        self._homing: HomingPlan | None = None
        self._rest_feet = resting_feet(self.config.resting_height, model)
        self._stand_feet = home_feet(model, -self.config.standing_height)
        self._feet = self._rest_feet.copy()
        self._height_offset = 0.0                   # standing_height changes while standing
        self._angles = inverse_kinematics(self._rest_feet, model).angles
        self._last_out: ControlOutput | None = None
        self._home0 = home_feet(model, 0.0)
        self._home0_fixed = FixedPoints(self._home0)  # for the step cap
        self._joints = JointSpeedLimit(self.config.max_joint_speed, self.config.rate_hz)
        # Eq. 13 for gaits that report no restrictedness (the fixed gaits): the free gait's table
        self._restrictedness = Restrictedness(smoothing=self.config.gait_params.smoothing, model=model)
        self._reach: tuple | None = None            # (key, posture.Reach) of the body_pose clamp
        self.posture_limited = False                # the last body_pose was clamped to the reach
        self._power: str | None = None              # the driver's servo_power (None: not known)
        self._stand_when_powered = False
        self._rest_is_start = True                  # resting emits the resting pose as is (power-up)
        self._touchdown = self._make_touchdown(self.config)
        self._footing: Footing | None = None        # of the cycle being computed

    # ---- inputs ----
    def configure(self, config: ControllerConfig) -> None:
        """New configuration, effective from the next cycle (raises ValueError if invalid)."""
        reason = validate_config(config, self.model)
        if reason:
            raise ValueError(reason)
        old = self.config
        self.config = config
        self._joints = JointSpeedLimit(config.max_joint_speed, config.rate_hz)
        self._follow.linear_speed, self._follow.angular_speed = config.posture_linear_speed, config.posture_angular_speed
        td = self._make_touchdown(config)
        td.transfer_from(self._touchdown)
        self._touchdown = td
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
        if not (isinstance(vx, _NUMBER) and math.isfinite(vx) and isinstance(vy, _NUMBER) and math.isfinite(vy)
                and isinstance(wz, _NUMBER) and math.isfinite(wz)):
            return f'cmd_vel with non-finite values {(vx, vy, wz)} ignored'
        cfg = self.config
        speed = math.hypot(vx, vy)
        if speed > cfg.max_linear_speed:
            k = cfg.max_linear_speed / speed
            vx, vy = vx * k, vy * k
        wz = min(max(wz, -cfg.max_angular_speed), cfg.max_angular_speed)
        self._cmd = (float(vx), float(vy), float(wz))
        self._cmd_time = now
        return None

    def set_foot_contacts(self, contact, force=None, stamp: float | None = None) -> None:
        """The latest foot contacts (``contact``: 6 bools, leg 1 first; ``force``: 6 normal forces
        in N, or None), applied at the next tick: a stance leg's touchdown is complete while its
        foot touches (the lift rule, ``tigerbug.control.touchdown``), and the free gait uses them.
        Until the first arrive, and once they are older than ``foot_contacts_timeout``, the
        controller is blind (the servo lag bound). ``stamp`` (s, the clock of ``tick``'s stamps):
        the time of the physics state they describe; they are then of the newest cycle whose
        targets were stamped ``foot_contacts_latency`` s before it or earlier (``Footing.lag``),
        and ignored when older than the one held or ``foot_contacts_max_age`` s before the last
        targets. Unstamped: of the last cycle. ValueError if malformed (nothing changes)."""
        self._touchdown.set_contacts(contact, force, stamp)

    @property
    def footing(self) -> Footing | None:
        """What the last walking cycle knew of the feet (``Footing``); None before one."""
        return self._footing

    def set_body_pose(self, pose: BodyPose) -> str | None:
        """The posture to walk with (from `body_pose`); None if accepted, else why not. The target
        is clamped before use to what the legs reach at the standing stance with room for half a
        stride in x and y (the pose nearest it on the way from neutral): an unreachable request
        (z = -10 m, x = 10 m, a 1.5 rad roll) never freezes the walk, and a neutral one recovers."""
        if not pose.is_finite():
            return 'body_pose with non-finite values ignored'
        gp = self.config.gait_params
        key = (self.config.standing_height, gp.stride_length, gp.foot_height)
        if self._reach is None or self._reach[0] != key:
            reach = Reach(self.model, home_feet(self.model, -key[0]), 0.5 * key[1])
            # and room for the swings: every foot lifted by foot_height, at home and half a stride out
            lift = np.array([0.0, 0.0, key[2]])
            reach.stances += [feet + lift for feet in reach.stances]
            self._reach = (key, reach)
        clamped, limited = self._reach[1].farthest(NEUTRAL, pose)
        self._posture_target = clamped
        self.posture_limited = limited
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
        if self._power_blocks_rise() and self.states.state in ('resting', 'sitting'):
            self._stand_when_powered = True
            return f'waiting for the servos to be powered (servo_power: {self._power})'
        if self.states.state == 'sitting':      # rise back from where the body is
            self._stand_feet = home_feet(self.model, -self.config.standing_height)
        return self.states.request_stand()

    def request_sit(self) -> str:
        return self.states.request_sit()

    def request_home(self) -> tuple[bool, str]:
        return self.states.request_home()

    # ---- queries ----
    @property
    def state(self) -> str:
        """resting, rising, standing, walking, sitting or homing (``STATES``)."""
        return self.states.state

    @property
    def gait(self) -> Gait | None:
        return self._gait

    @property
    def gait_name(self) -> str:
        return self._gait_name

    @property
    def angles(self) -> np.ndarray:
        return self._angles.copy()

    def resting_angles(self) -> np.ndarray:
        return inverse_kinematics(self._rest_feet, self.model).angles

    # ---- servo power and restarts ----
    POWER_STATES = ('powered', 'relaxed', 'disconnected')

    def set_power(self, state: str) -> str | None:
        """The driver's servo power state (`servo_power`). Returns what the controller did."""
        if state not in self.POWER_STATES:
            raise ValueError(f'servo power state must be one of {self.POWER_STATES}, got {state!r}')
        old, self._power = self._power, state
        if state == old:
            return None
        if state == 'relaxed' and self.states.state != 'resting':
            # The driver sat the robot down and powered off; its targets are not sent now. Sit
            # the same way (walk stopped, legs homed, body lowered over stand_time), never a jump:
            # a false 'relaxed' (another publisher) then only sits the robot down.
            self._stand_when_powered = True
            self.request_sit()
            return 'servos relaxed: sitting down to rest; rising again once they are powered'
        if state == 'powered' and self._stand_when_powered and self.states.state in ('resting', 'sitting'):
            self._stand_when_powered = False
            self.request_stand()
            return 'servos powered: rising'
        return None

    def _power_blocks_rise(self) -> bool:
        return self._power in ('relaxed', 'disconnected')

    def resume_from(self, angles) -> str:
        """Start from the robot's last commanded pose ((6, 3) or (18,) rad) instead of the resting
        pose, before the first cycle. With the body up, the legs step home one tripod at a time at
        the height the feet are at (then it stands); otherwise it moves to the resting pose within
        max_joint_speed. Returns what it does."""
        q = np.asarray(angles, dtype=float).reshape(LEG_COUNT, 3)
        if not np.all(np.isfinite(q)):
            return 'resting (the last pose is incomplete)'
        lo = np.array([j.lower for j in self.model.joint_limits])
        hi = np.array([j.upper for j in self.model.joint_limits])
        q = np.clip(q, lo, hi)
        self._angles = q.copy()
        self._rest_is_start = False
        feet = foot_positions(q, self.model)
        self._feet = feet.copy()
        cfg = self.config
        ground = float(np.min(feet[:, 2]))
        mid = -0.5 * (cfg.resting_height + cfg.standing_height)
        if ground < mid and np.all(inverse_kinematics(feet, self.model).reachable):
            home = home_feet(self.model, ground)
            cycles = 0.5 * (cfg.min_swing_time + cfg.max_swing_time) * cfg.rate_hz
            self._homing = HomingPlan.plan(feet, home, cycles)
            self._gait = self._build_gait(home, _ALL_STANCE, ground_z=ground)
            self._lift = 1.0
            self._height_offset = 0.0
            self.states.state = 'homing'
            return f'homing from the last pose (feet {-ground * 1000:.0f} mm below the body)'
        return 'resting: moving from the last pose to the resting pose'

    # ---- one cycle ----
    def tick(self, now: float, stamp: float | None = None) -> ControlOutput:
        """One cycle at ``now`` (s, monotonic). ``stamp`` (s): the time its joint targets are
        stamped with, in the clock of the foot contacts' stamps (``set_foot_contacts``)."""
        out = self._tick(now)
        self._touchdown.observe(out.angles, out.modes, stamp)
        return out

    def _tick(self, now: float) -> ControlOutput:
        cfg = self.config
        dt = 1.0 / cfg.rate_hz
        self._posture = follow_pose(self._posture, self._posture_target, cfg.posture_linear_speed * dt,
                                    cfg.posture_angular_speed * dt)
        state = self.states.state
        if state == 'resting':
            return self._tick_resting()
        if state == 'rising' and self._power_blocks_rise():
            return self._hold()                     # no board / servos off: wait where we are
        if state in ('rising', 'sitting'):
            return self._tick_rise_sit(dt)
        if state == 'homing':
            return self._tick_homing()
        return self._tick_walk(now, dt)

    # ---- the states' cycles ----
    def _tick_resting(self) -> ControlOutput:
        """The resting pose: body down on the ground, no posture. After ``resume_from`` the angles
        approach it within max_joint_speed (joint by joint) instead of jumping there."""
        feet = self._rest_feet
        ik = inverse_kinematics(feet, self.model)
        self._applied_pose = NEUTRAL
        if not self._rest_is_start:
            step = self.config.max_joint_speed / self.config.rate_hz
            d = ik.angles - self._angles
            if float(np.max(np.abs(d))) > 1e-12:
                angles = self._angles + np.clip(d, -step, step)
                fb = foot_positions(angles, self.model)
                return self._emit(Attempt(fb, _ALL_STANCE, NEUTRAL, fb, inverse_kinematics(fb, self.model)))
        return self._emit(Attempt(feet, _ALL_STANCE, NEUTRAL, feet, ik))

    def _tick_rise_sit(self, dt: float) -> ControlOutput:
        cfg = self.config
        states = self.states
        rate = (dt / cfg.stand_time) * (1.0 if states.state == 'rising' else -1.0)
        stand = self._stand_feet if states.state == 'sitting' else home_feet(self.model, -cfg.standing_height)
        last = self._applied_pose
        target = self._applied_pose_for

        def candidate(frac: float) -> Attempt:
            lift = min(1.0, max(0.0, self._lift + rate * frac))
            w = _smooth(lift)
            feet = self._rest_feet + (stand - self._rest_feet) * w
            pose = last.blend(target(w), frac)
            fb = pose.feet_in_body(feet)
            return Attempt(feet, _ALL_STANCE, pose, fb, inverse_kinematics(fb, self.model),
                           a_step=frac, a_pose=frac, progress=lift)

        best = largest_acceptable(candidate, self._acceptable)
        if best is None:
            return self._hold()
        self._lift = best.progress
        self._applied_pose = best.pose.raised(-self._height_offset)
        out = self._emit(best)
        if states.state == 'rising' and self._lift >= 1.0:
            states.state = 'standing'
            self._height_offset = 0.0
            self._v = self._v_moved = _ZERO3
            self._gait = self._build_gait(stand, _ALL_STANCE, ground_z=-cfg.standing_height)
        elif states.state == 'sitting' and self._lift <= 0.0:
            states.state = 'resting'
            self._gait = None
        return out

    def _tick_walk(self, now: float, dt: float) -> ControlOutput:
        cfg = self.config
        gait = self._gait
        assert gait is not None
        states = self.states
        fresh = now - self._cmd_time <= cfg.cmd_vel_timeout
        target = self._cmd if (fresh and not states.pending) else _ZERO3
        v = ramp_velocity(self._v, target, cfg.max_linear_accel, cfg.max_angular_accel, dt)
        step = self._cap(BodyStep(v[0] * dt, v[1] * dt, v[2] * dt), gait)
        # standing_height changed while standing: move the body there at the posture speed
        h0 = self._height_offset
        goal = cfg.standing_height + gait.ground_z
        dz = cfg.posture_linear_speed * dt
        height = h0 + min(max(goal - h0, -dz), dz)
        footing = self._footing = self._touchdown.footing(now, cfg.use_foot_contacts)
        # the walking posture: body_pose on top of the plane of the supporting feet (the stance
        # feet that touch where the contacts are measured, else the commanded stance feet)
        self._follow.update(gait.feet, supporting(gait.modes, footing), gait.ground_z, dt, cfg.follow_ground)
        applied, posture = self._applied_pose, self._follow.posture(self._posture)
        # The pose applied moves at most at the posture's rate limits (twice: body_pose and the
        # ground follower each move at them) from the pose the last cycle took: after held or
        # scaled-down cycles the rate-limited posture has run on ahead, and catching it up in one
        # cycle (at the joint speed cap) tilted the body faster than the servos follow -- the
        # falls bench/hostile.py found (issue 18 point 4).
        posture = follow_pose(applied, posture, 2.0 * cfg.posture_linear_speed * dt, 2.0 * cfg.posture_angular_speed * dt)
        model = self.model
        last_angles = self._angles
        last_feet = self._last_out.feet_body if self._last_out is not None else None

        # The gait's transition gets each attempt's pose: the same pose the IK below uses, so a
        # gait's restrictedness (the free gait's) is that of the angles commanded.
        def attempt(a_step: float, a_pose: float, commanded: BodyStep = step, slow: bool = False) -> Attempt:
            bs = step if a_step == 1.0 else BodyStep(step.dx * a_step, step.dy * a_step, step.dyaw * a_step)
            pose = applied.blend(posture, a_pose).raised(h0 + (height - h0) * a_pose)
            trial = gait.transition(bs, commanded, None if pose.is_neutral else pose, footing)  # None: cheaper
            out = trial.output
            feet_body = pose.feet_in_body(out.feet)
            ik = walk_ik(feet_body, cfg.ik, last_angles, last_feet, gait.cycle, cfg.rehome_every, model)
            return Attempt(out.feet, out.modes, pose, feet_body, ik,
                           a_step=a_step, a_pose=a_pose, step=bs, transition=trial, slow=slow)

        # Everything this cycle asks for; else the walk first (posture held), then the posture;
        # last resort: the body and posture still, the swings at their slowest. After a
        # scale-down the step recovers within the acceleration limits.
        a_max = min(1.0, self._alpha + recovery_rate(v, cfg.max_linear_accel, cfg.max_angular_accel, dt))
        best = search_walk(attempt, lambda: attempt(0.0, 0.0, BodyStep(), True), self._acceptable, a_max)
        if best is None:
            out = self._hold()
            self._v = _ZERO3
            self._alpha = 0.0
            return out
        assert best.transition is not None
        gout = gait.commit(best.transition)
        restrictedness: np.ndarray | list[float] = gout.restrictedness
        if not gait.reports_restrictedness:           # the fixed gaits
            restrictedness = self._commanded_restrictedness(gout.feet, gout.modes, best.ik.angles)
        moved = gait.body_moved
        self._v = (step.dx / dt, step.dy / dt, step.dyaw / dt)       # ramp state: the commanded
        self._v_moved = (float(moved.dx) / dt, float(moved.dy) / dt, float(moved.dyaw) / dt)
        self._alpha = best.a_step if not step.is_zero() else 1.0
        self._height_offset = h0 + (height - h0) * best.a_pose
        self._applied_pose = best.pose.raised(-self._height_offset)
        walking = (SWING in gout.modes.tolist() or not moved.is_zero() or not step.is_zero()
                   or gait.walking)
        states.state = 'walking' if walking else 'standing'
        # blind, every stance foot counts as touching: the stability margin of the modes as they are
        out = self._emit(best, gout.phase, restrictedness, None if footing.blind else footing.touching())
        if states.state == 'standing' and states.pending:
            self._start_pending()
        return out

    def _tick_homing(self) -> ControlOutput:
        h = self._homing
        gait = self._gait
        assert h is not None and gait is not None
        ground = gait.ground_z
        foot_height = self.config.gait_params.foot_height
        last, target = self._applied_pose, self._applied_pose_for(1.0)

        def candidate(frac: float) -> Attempt:
            progress, feet, modes = h.at(frac, foot_height, ground)
            pose = last.blend(target, frac)
            fb = pose.feet_in_body(feet)
            return Attempt(feet, modes, pose, fb, inverse_kinematics(fb, self.model), a_step=frac, a_pose=frac,
                           progress=progress)

        best = largest_acceptable(candidate, self._acceptable)
        if best is None:
            return self._hold()
        self._applied_pose = best.pose.raised(-self._height_offset)
        out = self._emit(best)
        h.advance(best.progress, best.feet)
        if h.done:
            states = self.states
            self._homing = None
            self._gait = self._build_gait(h.home, _ALL_STANCE, ground_z=ground)
            states.state = 'standing'
            states.drop('home')
            if states.wants('sit'):
                states.drop('sit')
                self._begin_sit()
        return out

    def _start_pending(self) -> None:
        """The walk has stopped: home the legs (for 'home' and before sitting), then sit."""
        gait = self._gait
        assert gait is not None
        states = self.states
        home = home_feet(self.model, gait.ground_z)
        feet = gait.feet
        if states.wants('home') or (states.wants('sit') and off_home(feet, home).any()):
            cfg = self.config
            cycles = 0.5 * (cfg.min_swing_time + cfg.max_swing_time) * cfg.rate_hz
            self._homing = HomingPlan.plan(feet, home, cycles)
            states.state = 'homing'
            self._follow.reset()        # homing blends from the pose applied to one without it
            return
        if states.wants('sit'):
            states.drop('sit')
            self._begin_sit()

    def _begin_sit(self) -> None:
        """Lower the body from where it stands now (feet at home) to the resting pose."""
        ground = self._gait.ground_z if self._gait is not None else -self.config.standing_height
        self._stand_feet = home_feet(self.model, ground - self._height_offset)
        self.states.state = 'sitting'
        self._lift = 1.0
        self._height_offset = 0.0
        self._gait = None
        self._follow.reset()            # the sit blends from the pose applied to one without it

    # ---- helpers ----
    @staticmethod
    def _make_touchdown(cfg: ControllerConfig) -> Touchdown:
        return Touchdown(cfg.rate_hz, cfg.max_joint_speed, cfg.touchdown_margin, cfg.foot_contacts_timeout,
                         cfg.foot_contacts_latency, cfg.foot_contacts_max_age)

    def _acceptable(self, ik) -> bool:
        return self._joints.acceptable(ik, self._angles)

    def _build_gait(self, feet, modes, ground_z: float | None = None) -> Gait:
        if ground_z is None and self._gait is not None:
            ground_z = self._gait.ground_z
        return make_gait(self._gait_name, feet, modes, self.config.effective_gait_params(), self.model,
                         ground_z=ground_z)

    def _cap(self, step: BodyStep, gait: Gait) -> BodyStep:
        """Cap the step so no foot (at home or where it stands) travels more than step_length
        per cycle, nor faster than the gait can swing (the whole step is scaled: the turning
        radius stays)."""
        if step.is_zero():
            return step
        cap = min(self.config.gait_params.step_length, gait.max_travel_per_cycle())
        return cap_step(step, cap, gait.feet.tolist(), self._home0_fixed)

    def _commanded_restrictedness(self, feet: np.ndarray, modes: np.ndarray, angles: np.ndarray) -> list[float]:
        """Each leg's total R (Eq. 13, the free gait's table and smoothing) of the joint angles
        commanded this cycle; the neighbour distance that counts is the one each foot moved
        towards since the last cycle (4.4). The angles are the IK's, not computed again."""
        return self._restrictedness.thesis_totals(feet, angles, feet - self._feet, modes)

    def _applied_pose_for(self, weight: float) -> BodyPose:
        return self._posture.scaled(weight).raised(self._height_offset)

    def _emit(self, a: Attempt, phase: np.ndarray = _NANS, restrictedness: np.ndarray | list[float] = _ZEROS,
              touching: np.ndarray | None = None) -> ControlOutput:
        """The cycle's output from the attempt taken (and the state it left)."""
        self._angles = a.ik.angles
        self._feet = a.feet
        gait = self._gait
        pose = a.pose
        state = self.states.state
        out = ControlOutput(
            angles=a.ik.angles.copy(), feet=a.feet.copy(), feet_body=a.feet_body.copy(), modes=a.modes.copy(),
            state=state, gait=self._gait_name,
            pattern=gait.pattern_name if state == 'walking' and gait is not None else '',
            cycle=gait.cycle if gait is not None else 0,
            converged_cycle=gait.converged_cycle if gait is not None else 0,
            phase=np.array(phase, dtype=float), restrictedness=np.array(restrictedness, dtype=float),
            # the stability check counts only the stance feet that touch (with foot contact)
            stability_margin=stability_margin(a.feet, a.modes if touching is None else
                                              np.where(touching, a.modes, SWING), (pose.x, pose.y)),
            velocity=self._v_moved if gait is not None else _ZERO3,
            scale=a.fraction, posture=pose)
        self._last_out = out
        return out

    def _hold(self) -> ControlOutput:
        """Nothing reachable this cycle: repeat the last output (no motion at all)."""
        last = self._last_out
        if last is None:
            feet = self._rest_feet
            last = self._emit(Attempt(feet, _ALL_STANCE, NEUTRAL, feet, inverse_kinematics(feet, self.model),
                                      a_step=0.0, a_pose=0.0))
        out = replace(last, held=True, scale=0.0, state=self.states.state)
        self._last_out = out
        return out


__all__ = ['STATES', 'ControlOutput', 'Controller', 'ControllerConfig', 'validate_config']
