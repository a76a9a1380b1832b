"""What a joystick's sticks and buttons mean: the ROS-free state of the joystick teleop.

``JoyTeleop.update(axes, buttons, now)`` takes one sensor_msgs/Joy (its axes and buttons) and
returns a ``JoyReaction``: a walking velocity to publish (or the one stop), a body pose, the
gait_controller services to call. ``JoyTeleop.poll(now)`` is the repeat timer: the command again
at ``repeat_rate`` while the deadman is held, and one stop when the joystick goes quiet for
``joy_timeout`` s (unplugged, joy node stopped). Plain floats for time, so it is tested without ROS.

Safety: nothing moves unless the deadman button is held -- no velocity, no posture, no service
(stand, sit, home, gait) -- and releasing it sends exactly one stop. While the posture button is
held too, the sticks place the body (x, y, roll, pitch within the limits) instead of walking.

Mappings (``JoyMapping``) are small YAML files, shipped for the usual pads in the package's
config/ (joy_xbox.yaml, joy_f710.yaml, joy_ps4.yaml) and selected by name or path:

    axes:    {linear_x: {axis: 1, scale: 1.0}, linear_y: {axis: 0}, angular_z: {axis: 3}, ...}
    buttons: {deadman: 4, turbo: 5, posture: 0, neutral: 1, stand: 7, sit: 6, home: 2, gait: 3}

Axis values are -1..1 (the joy node's), scaled by ``scale`` (-1 flips a stick) and by the
configured maxima; ``deadzone`` around 0 is read as 0.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

from tigerbug.body import NEUTRAL, BodyPose
from tigerbug.gait import gait_names

from .keymap import Velocity

AXES = ('linear_x', 'linear_y', 'angular_z', 'body_x', 'body_y', 'body_roll', 'body_pitch')
BUTTONS = ('deadman', 'turbo', 'posture', 'neutral', 'stand', 'sit', 'home', 'gait')
GAITS = gait_names()           # the registry's (tigerbug.gait), cycled in its order


@dataclass(frozen=True)
class Axis:
    axis: int = -1                  # index into Joy.axes; -1: not mapped
    scale: float = 1.0


@dataclass(frozen=True)
class JoyMapping:
    name: str
    axes: dict[str, Axis]
    buttons: dict[str, int]         # -1: not mapped

    @classmethod
    def from_dict(cls, data: dict, name: str = '') -> 'JoyMapping':
        """ValueError with the reason for anything that is not a mapping."""
        if not isinstance(data, dict):
            raise ValueError(f'joystick mapping {name!r} is not a YAML mapping')
        unknown = set(data) - {'axes', 'buttons', 'name'}
        if unknown:
            raise ValueError(f'joystick mapping {name!r}: unknown sections {sorted(unknown)} (axes, buttons)')
        axes_in, buttons_in = data.get('axes') or {}, data.get('buttons') or {}
        if not isinstance(axes_in, dict) or not isinstance(buttons_in, dict):
            raise ValueError(f'joystick mapping {name!r}: axes and buttons must be mappings')
        bad = (set(axes_in) - set(AXES)) | (set(buttons_in) - set(BUTTONS))
        if bad:
            raise ValueError(f'joystick mapping {name!r}: unknown names {sorted(bad)}; axes: '
                             f'{", ".join(AXES)}; buttons: {", ".join(BUTTONS)}')
        axes = {}
        for key in AXES:
            spec = axes_in.get(key, {'axis': -1})
            if isinstance(spec, int) and not isinstance(spec, bool):
                spec = {'axis': spec}
            if not isinstance(spec, dict) or set(spec) - {'axis', 'scale'}:
                raise ValueError(f'joystick mapping {name!r}: axes.{key} must be {{axis: N, scale: S}}')
            index, scale = spec.get('axis', -1), spec.get('scale', 1.0)
            if isinstance(index, bool) or not isinstance(index, int) or index < -1:
                raise ValueError(f'joystick mapping {name!r}: axes.{key}.axis must be an index >= -1')
            if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale):
                raise ValueError(f'joystick mapping {name!r}: axes.{key}.scale must be a number')
            axes[key] = Axis(index, float(scale))
        buttons = {}
        for key in BUTTONS:
            index = buttons_in.get(key, -1)
            if isinstance(index, bool) or not isinstance(index, int) or index < -1:
                raise ValueError(f'joystick mapping {name!r}: buttons.{key} must be an index >= -1')
            buttons[key] = index
        if buttons['deadman'] < 0:
            raise ValueError(f'joystick mapping {name!r}: buttons.deadman is required (no motion unless held)')
        return cls(str(data.get('name', name)), axes, buttons)

    @classmethod
    def load(cls, path: str | Path) -> 'JoyMapping':
        import yaml
        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f'joystick mapping {path}: {exc}') from None
        return cls.from_dict(data, path.stem)


@dataclass(frozen=True)
class JoyConfig:
    max_linear_speed: float = 0.1           # m/s at full stick
    max_angular_speed: float = 0.6          # rad/s at full stick
    turbo_factor: float = 1.5               # with the turbo button (still clamped by the controller)
    deadzone: float = 0.05
    repeat_rate: float = 10.0               # Hz while the deadman is held
    joy_timeout: float = 0.5                # s without a Joy message: stop
    posture_limits: BodyPose = field(default_factory=lambda: BodyPose(0.03, 0.03, 0.0, 0.2, 0.2, 0.0))


@dataclass
class JoyReaction:
    velocity: Velocity | None = None        # publish this on cmd_vel
    pose: BodyPose | None = None            # publish this on body_pose_cmd
    services: list[str] = field(default_factory=list)   # 'stand' | 'sit' | 'home' | 'set_gait <name>'
    refused: list[str] = field(default_factory=list)    # buttons pressed without the deadman


class JoyTeleop:
    """See the module docstring."""

    def __init__(self, mapping: JoyMapping, config: JoyConfig | None = None, gait: str = 'tripod'):
        self.mapping = mapping
        self.config = config or JoyConfig()
        self.gait = gait if gait in GAITS else GAITS[0]
        self.pose = NEUTRAL
        self.velocity = Velocity()
        self._held = False                  # the deadman, last message
        self._moving = False                # a non-zero velocity was sent and not yet stopped
        self._buttons: tuple[int, ...] = ()
        self._last_msg = -math.inf
        self._last_pub = -math.inf

    def _axis(self, axes: Sequence[float], key: str) -> float:
        a = self.mapping.axes[key]
        if a.axis < 0 or a.axis >= len(axes):
            return 0.0
        v = float(axes[a.axis])
        if not math.isfinite(v) or abs(v) <= self.config.deadzone:
            return 0.0
        return max(-1.0, min(1.0, v)) * a.scale

    def _button(self, buttons: Sequence[int], key: str) -> bool:
        i = self.mapping.buttons[key]
        return 0 <= i < len(buttons) and bool(buttons[i])

    def _pressed(self, buttons: Sequence[int], key: str) -> bool:
        """The button went down in this message (edge)."""
        i = self.mapping.buttons[key]
        before = 0 <= i < len(self._buttons) and bool(self._buttons[i])
        return self._button(buttons, key) and not before

    def update(self, axes: Sequence[float], buttons: Sequence[int], now: float) -> JoyReaction:
        r = JoyReaction()
        self._last_msg = now
        held = self._button(buttons, 'deadman')
        edges = {k: self._pressed(buttons, k) for k in ('stand', 'sit', 'home', 'gait', 'neutral')}
        self._buttons = tuple(int(b) for b in buttons)
        if not held:
            r.refused = [k for k, down in edges.items() if down]
            if self._held or self._moving:
                r.velocity = Velocity()                 # released: one stop
                self._moving = False
            self._held = False
            self.velocity = Velocity()
            return r
        self._held = True
        for key, service in (('stand', 'stand'), ('sit', 'sit'), ('home', 'home')):
            if edges[key]:
                r.services.append(service)
        if edges['gait']:
            self.gait = GAITS[(GAITS.index(self.gait) + 1) % len(GAITS)]
            r.services.append(f'set_gait {self.gait}')
        if edges['neutral']:
            self.pose = NEUTRAL
            r.pose = self.pose
        cfg = self.config
        if self._button(buttons, 'posture'):
            lim = cfg.posture_limits
            pose = replace(self.pose, x=self._axis(axes, 'body_x') * lim.x, y=self._axis(axes, 'body_y') * lim.y,
                           roll=self._axis(axes, 'body_roll') * lim.roll,
                           pitch=self._axis(axes, 'body_pitch') * lim.pitch)
            if pose != self.pose:
                self.pose = pose
                r.pose = pose
            velocity = Velocity()                       # posing, not walking
        else:
            k = cfg.turbo_factor if self._button(buttons, 'turbo') else 1.0
            vx, vy = self._axis(axes, 'linear_x'), self._axis(axes, 'linear_y')
            n = math.hypot(vx, vy)
            if n > 1.0:
                vx, vy = vx / n, vy / n
            velocity = Velocity(vx * cfg.max_linear_speed * k, vy * cfg.max_linear_speed * k,
                                self._axis(axes, 'angular_z') * cfg.max_angular_speed * k)
        if not velocity.is_zero or self._moving:
            r.velocity = velocity
            self._last_pub = now
        self._moving = not velocity.is_zero
        self.velocity = velocity
        return r

    def poll(self, now: float) -> Velocity | None:
        """The repeat timer: the command again while held and moving; one stop when the joystick
        went quiet for joy_timeout s."""
        if self._moving and now - self._last_msg > self.config.joy_timeout:
            self._moving = self._held = False
            self.velocity = Velocity()
            return Velocity()
        if self._held and self._moving and now - self._last_pub >= 1.0 / self.config.repeat_rate:
            self._last_pub = now
            return self.velocity
        return None


def mapping_names() -> tuple[str, ...]:
    return ('xbox', 'f710', 'ps4')


__all__ = ['AXES', 'BUTTONS', 'Axis', 'JoyConfig', 'JoyMapping', 'JoyReaction', 'JoyTeleop', 'mapping_names']
