"""What the keys mean: the ROS-free state of the keyboard teleop (no rclpy, no terminal).

``Teleop.press(key, now)`` turns one key into a ``Reaction`` (a velocity to publish now, a body
pose to publish, a service to call, quit); ``Teleop.poll(now)`` says what the repeat timer has to
publish (the command again at ``repeat_rate``, or the stop once no walking key arrived for
``key_timeout`` s). Times are plain floats in seconds (``time.monotonic()``), so all of this is
testable without a clock or a terminal.

Walking keys follow teleop_twist_keyboard (u i o / j k l / m , .; shift for holonomic, i.e.
sideways, walking). Posture keys step the body pose: each step is a differential move in the
current body frame, so steps compound like the thesis' posture function (5.2.1, Figure 18).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from tigerbug.body import NEUTRAL, BodyPose

# key -> (x, y, yaw) direction, as teleop_twist_keyboard's moveBindings (x, y, _, th).
MOVE_BINDINGS: dict[str, tuple[int, int, int]] = {
    'i': (1, 0, 0), 'o': (1, 0, -1), 'j': (0, 0, 1), 'l': (0, 0, -1),
    'u': (1, 0, 1), ',': (-1, 0, 0), '.': (-1, 0, 1), 'm': (-1, 0, -1),
    # holonomic (shift): sideways instead of turning
    'U': (1, 1, 0), 'I': (1, 0, 0), 'O': (1, -1, 0), 'J': (0, 1, 0),
    'L': (0, -1, 0), 'M': (-1, 1, 0), '<': (-1, 0, 0), '>': (-1, -1, 0),
    # cursor keys, for people who reach for them
    'up': (1, 0, 0), 'down': (-1, 0, 0), 'left': (0, 0, 1), 'right': (0, 0, -1),
}
STOP_KEYS = frozenset({'k', 'K', ' '})
QUIT_KEYS = frozenset({'q', 'Q', '\x03', '\x04'})     # q (Q: caps lock), Ctrl-C, Ctrl-D (raw: no signals)

# key -> (linear factor sign, angular factor sign): +1 = faster by speed_step, -1 = slower.
SPEED_BINDINGS: dict[str, tuple[int, int]] = {
    '+': (1, 1), '=': (1, 1), '-': (-1, -1),
    ']': (1, 0), '[': (-1, 0),
    '}': (0, 1), '{': (0, -1),
}

# key -> (axis, sign): a differential step along/about a body axis.
POSTURE_BINDINGS: dict[str, tuple[str, int]] = {
    'w': ('x', 1), 's': ('x', -1),            # forward / back
    'a': ('y', 1), 'd': ('y', -1),            # left / right
    'r': ('z', 1), 'f': ('z', -1),            # up / down
    'W': ('pitch', 1), 'S': ('pitch', -1),    # nose down / nose up (REP-103: +pitch = nose down)
    'A': ('roll', -1), 'D': ('roll', 1),      # lean left / lean right
    'R': ('yaw', 1), 'F': ('yaw', -1),        # turn left / turn right
}
NEUTRAL_KEYS = frozenset({'n'})

GAIT_BINDINGS: dict[str, str] = {'1': 'tripod', '2': 'ripple', '3': 'wave', '4': 'free'}
HOME_KEYS = frozenset({'0'})

LINEAR_AXES = ('x', 'y', 'z')
ANGULAR_AXES = ('roll', 'pitch', 'yaw')

# The key map as shown on screen (at most 80 columns, 9 rows).
HELP = (
    'Walk: hold a key (stop {timeout:.1f} s after release)  | Body posture (compounds):',
    '   u    i    o     U    I    O     | w/s forward/back  W/S pitch down/up',
    '   j    k    l     J    K    L     | a/d left/right    A/D roll left/right',
    '   m    ,    .     M    <    >     | r/f up/down       R/F yaw left/right',
    '   shift = sideways   k/space: stop | n   neutral posture',
    '+/- all speeds  ]/[ linear  }}/{{ angular (x{up:.2f}/x{down:.2f})',
    'Gait: 1 tripod  2 ripple  3 wave  4 free    0 home        q / Ctrl-C: quit',
)


@dataclass(frozen=True)
class Velocity:
    """A walking command in base_link: m/s, m/s, rad/s."""
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0

    @property
    def is_zero(self) -> bool:
        return self.x == 0.0 and self.y == 0.0 and self.yaw == 0.0


STOP = Velocity()


@dataclass(frozen=True)
class TeleopConfig:
    linear_speed: float = 0.05          # m/s, initial
    angular_speed: float = 0.3          # rad/s, initial
    max_linear_speed: float = 0.1       # m/s
    max_angular_speed: float = 1.0      # rad/s
    speed_step: float = 0.1             # fraction per speed key
    repeat_rate: float = 10.0           # Hz
    key_timeout: float = 0.8            # s without a walking key -> stop
    posture_step_linear: float = 0.005  # m per posture key
    posture_step_angular: float = 0.02  # rad per posture key
    posture_limits: BodyPose = field(default_factory=lambda: BodyPose(0.03, 0.03, 0.03, 0.2, 0.2, 0.2))

    def __post_init__(self):
        if not self.repeat_rate > 0 or not self.key_timeout > 0:
            raise ValueError('repeat_rate and key_timeout must be positive')


@dataclass(frozen=True)
class Reaction:
    """What one key asks the node to do."""
    velocity: Velocity | None = None    # publish this on cmd_vel now
    pose: BodyPose | None = None        # publish this on body_pose_cmd
    gait: str | None = None             # call set_gait with this gait
    home: bool = False                  # call home
    quit: bool = False
    redraw: bool = False                # something shown on screen changed


def clamp_pose(pose: BodyPose, limits: BodyPose) -> BodyPose:
    """Each component of ``pose`` clamped to +-the same component of ``limits``."""
    def c(name):
        lim = abs(getattr(limits, name))
        return max(-lim, min(lim, getattr(pose, name)))
    return BodyPose(*(c(n) for n in LINEAR_AXES + ANGULAR_AXES))


def posture_step(axis: str, sign: int, config: TeleopConfig) -> BodyPose:
    """The differential move of one posture key, in the current body frame (5.2.1, Figures 16-17)."""
    step = config.posture_step_linear if axis in LINEAR_AXES else config.posture_step_angular
    return replace(NEUTRAL, **{axis: sign * step})


class Teleop:
    """Current speeds, walking command, body pose and the repeat/timeout timer."""

    def __init__(self, config: TeleopConfig | None = None):
        self.config = config or TeleopConfig()
        self.linear_speed = min(self.config.linear_speed, self.config.max_linear_speed)
        self.angular_speed = min(self.config.angular_speed, self.config.max_angular_speed)
        self.direction = (0, 0, 0)
        self.posture = NEUTRAL
        self.moving = False                 # a walking key is held (arrived within key_timeout)
        self._last_key = -math.inf
        self._next_publish = math.inf

    # -- configuration ------------------------------------------------------------------------
    def reconfigure(self, config: TeleopConfig) -> None:
        """New parameters: speeds follow changed initial values and stay within the maxima."""
        old, self.config = self.config, config
        if config.linear_speed != old.linear_speed:
            self.linear_speed = config.linear_speed
        if config.angular_speed != old.angular_speed:
            self.angular_speed = config.angular_speed
        self.linear_speed = min(self.linear_speed, config.max_linear_speed)
        self.angular_speed = min(self.angular_speed, config.max_angular_speed)
        self.posture = clamp_pose(self.posture, config.posture_limits)

    # -- the command --------------------------------------------------------------------------
    @property
    def velocity(self) -> Velocity:
        """The walking command: direction times speed. Diagonals keep |v| = linear speed."""
        if not self.moving:
            return STOP
        dx, dy, dyaw = self.direction
        norm = math.hypot(dx, dy)
        scale = self.linear_speed / norm if norm else 0.0
        return Velocity(dx * scale + 0.0, dy * scale + 0.0, dyaw * self.angular_speed + 0.0)

    def _scale_speeds(self, lin: int, ang: int) -> None:
        step = self.config.speed_step
        if lin:
            self.linear_speed = _scaled(self.linear_speed, lin, step, self.config.max_linear_speed)
        if ang:
            self.angular_speed = _scaled(self.angular_speed, ang, step, self.config.max_angular_speed)

    # -- keys -----------------------------------------------------------------------------------
    def press(self, key: str, now: float) -> Reaction:
        if key in QUIT_KEYS:
            self._halt()
            return Reaction(velocity=STOP, quit=True, redraw=True)
        if key in MOVE_BINDINGS:
            direction = MOVE_BINDINGS[key]
            changed = not self.moving or direction != self.direction
            self.direction = direction
            self.moving = True
            self._last_key = now
            if changed:                      # a new command goes out at once, then at repeat_rate
                self._next_publish = now + 1.0 / self.config.repeat_rate
                return Reaction(velocity=self.velocity, redraw=True)
            return Reaction()
        if key in SPEED_BINDINGS:
            self._scale_speeds(*SPEED_BINDINGS[key])
            return Reaction(velocity=self.velocity if self.moving else None, redraw=True)
        if key in POSTURE_BINDINGS:
            axis, sign = POSTURE_BINDINGS[key]
            stepped = self.posture.compose(posture_step(axis, sign, self.config))
            self.posture = clamp_pose(stepped, self.config.posture_limits)
            return Reaction(pose=self.posture, redraw=True)
        if key in NEUTRAL_KEYS:
            self.posture = NEUTRAL
            return Reaction(pose=self.posture, redraw=True)
        if key in GAIT_BINDINGS:
            return Reaction(gait=GAIT_BINDINGS[key], redraw=True)
        if key in HOME_KEYS:
            return Reaction(home=True, redraw=True)
        # k, space, and any key without a meaning: stop (as teleop_twist_keyboard does).
        self._halt()
        return Reaction(velocity=STOP, redraw=True)

    def _halt(self) -> None:
        self.moving = False
        self.direction = (0, 0, 0)
        self._next_publish = math.inf

    # -- the repeat timer -----------------------------------------------------------------------
    def poll(self, now: float) -> Velocity | None:
        """The command to re-publish now, STOP once walking keys stopped arriving, else None."""
        if not self.moving:
            return None
        if now - self._last_key >= self.config.key_timeout:
            self._halt()
            return STOP
        if now >= self._next_publish:
            period = 1.0 / self.config.repeat_rate
            self._next_publish += period
            if self._next_publish <= now:    # fell behind (a stalled loop): no burst
                self._next_publish = now + period
            return self.velocity
        return None

    def time_to_poll(self, now: float) -> float | None:
        """Seconds until ``poll`` has something to say (None: nothing is scheduled)."""
        if not self.moving:
            return None
        deadline = min(self._next_publish, self._last_key + self.config.key_timeout)
        return max(0.0, deadline - now)


def _scaled(value: float, sign: int, step: float, maximum: float) -> float:
    """``value`` one speed step up or down, within [maximum / 100, maximum]."""
    value *= (1.0 + step) if sign > 0 else (1.0 - step)
    return max(maximum / 100.0, min(maximum, value))
