"""teleop_joy: drive TigerBug with a joystick (sensor_msgs/Joy from the standard `joy` node).

    ros2 run joy joy_node &
    ros2 run tigerbug_teleop teleop_joy --ros-args -p mapping:=ps4

Topics and services (relative names):
  sub joy                    sensor_msgs/Joy (sensor-data QoS: best effort, also hears reliable)
  pub cmd_vel                geometry_msgs/Twist (TwistStamped with cmd_vel_stamped:=true)
  pub body_pose_cmd          geometry_msgs/Pose (transient local), while the posture button is held
  call gait_controller/stand, /sit, /home (std_srvs/Trigger), gait_controller/set_gait

No motion unless the deadman button is held; its release sends one stop (``joymap``). A mapping
is a shipped name (xbox, f710, ps4: share/tigerbug_teleop/config/joy_<name>.yaml) or a path.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Joy
from std_srvs.srv import Trigger
from tigerbug_msgs.srv import SetGait

from tigerbug.config import parameter
from tigerbug.body import BodyPose
from tigerbug.ros.ament import ExecutableNotFound, share_directory
from tigerbug.ros.frames import FRAME_PREFIX, frame
from tigerbug.ros.main import run_node
from tigerbug.ros.params import ParameterSet, params_of

from .joymap import JoyConfig, JoyMapping, JoyTeleop, mapping_names
from .keymap import Velocity
from .output import TeleopOutput

PACKAGE = 'tigerbug_teleop'


@dataclass(frozen=True)
class TeleopJoyParams:
    """teleop_joy's parameters (ROS parameters of the same names)."""

    mapping: str = parameter(
        'xbox', f'joystick layout: {", ".join(mapping_names())} (shipped) or a YAML path', read_only=True)
    cmd_vel_stamped: bool = parameter(False, 'publish geometry_msgs/TwistStamped on cmd_vel instead of Twist '
        '(the name gait_controller uses)', read_only=True)
    frame_id: str = parameter('base_link', 'header.frame_id of TwistStamped (under frame_prefix)', read_only=True)
    max_linear_speed: float = parameter(0.1, 'm/s at full stick', min=0.0, max=1.0)
    max_angular_speed: float = parameter(0.6, 'rad/s at full stick', min=0.0, max=5.0)
    turbo_factor: float = parameter(1.5, 'speed factor while the turbo button is held', min=1.0, max=5.0)
    deadzone: float = parameter(0.05, 'stick values within this of 0 read as 0', min=0.0, max=0.9)
    repeat_rate: float = parameter(10.0, 'Hz: the command again while the deadman is held', min=1.0, max=100.0)
    joy_timeout: float = parameter(0.5, 's without a Joy message (unplugged) before one stop', min=0.05, max=10.0)
    max_body_x: float = parameter(0.03, 'm: body x at full stick in posture mode', min=0.0, max=0.2)
    max_body_y: float = parameter(0.03, 'm: body y at full stick in posture mode', min=0.0, max=0.2)
    max_body_roll: float = parameter(0.2, 'rad: body roll at full stick in posture mode', min=0.0, max=1.0)
    max_body_pitch: float = parameter(0.2, 'rad: body pitch at full stick in posture mode', min=0.0, max=1.0)


PARAMS = [
    *params_of(TeleopJoyParams),
    FRAME_PREFIX,
]


def mapping_path(name: str) -> Path:
    """A shipped mapping's file, or ``name`` as a path. FileNotFoundError if neither."""
    if name in mapping_names():
        try:
            path = share_directory(PACKAGE) / 'config' / f'joy_{name}.yaml'
        except ExecutableNotFound as exc:
            raise FileNotFoundError(str(exc)) from None
    else:
        path = Path(name)
    if not path.is_file():
        raise FileNotFoundError(f'no joystick mapping {name!r} ({path}); shipped: {", ".join(mapping_names())}')
    return path


def config_from(v: dict) -> JoyConfig:
    return JoyConfig(max_linear_speed=v['max_linear_speed'], max_angular_speed=v['max_angular_speed'],
                     turbo_factor=v['turbo_factor'], deadzone=v['deadzone'], repeat_rate=v['repeat_rate'],
                     joy_timeout=v['joy_timeout'],
                     posture_limits=BodyPose(v['max_body_x'], v['max_body_y'], 0.0, v['max_body_roll'],
                                             v['max_body_pitch'], 0.0))


class TeleopJoy(Node):
    def __init__(self):
        super().__init__('teleop_joy')
        self.params = ParameterSet(self, PARAMS, on_change=self._reconfigure)
        path = mapping_path(self.params.mapping)
        self.teleop = JoyTeleop(JoyMapping.load(path), config_from(self.params.as_dict()))
        self.stamped = bool(self.params.cmd_vel_stamped)
        self.output = TeleopOutput(self, self.stamped,
                                   lambda: frame(self.params.frame_prefix, self.params.frame_id))
        self._triggers = {name: self.create_client(Trigger, f'gait_controller/{name}') for name in ('stand', 'sit', 'home')}
        self._set_gait = self.create_client(SetGait, 'gait_controller/set_gait')
        self.create_subscription(Joy, 'joy', self._on_joy, qos_profile_sensor_data)
        self.create_timer(0.02, self._tick)
        b = self.teleop.mapping.buttons
        self.get_logger().info(
            f'teleop_joy: mapping {self.teleop.mapping.name} ({path}); hold button {b["deadman"]} (deadman) '
            f'to move; cmd_vel ({"TwistStamped" if self.stamped else "Twist"})')

    def _reconfigure(self, values: dict) -> str | None:
        self.teleop.config = config_from(values)
        return None

    def _on_joy(self, msg: Joy) -> None:
        r = self.teleop.update(list(msg.axes), list(msg.buttons), time.monotonic())
        if r.refused:
            self.get_logger().warn(f'{", ".join(r.refused)} ignored: hold the deadman button '
                                   f'({self.teleop.mapping.buttons["deadman"]})', throttle_duration_sec=1.0)
        if r.velocity is not None:
            self.publish_velocity(r.velocity)
        if r.pose is not None:
            self.publish_pose(r.pose)
        for service in r.services:
            self._call(service)

    def _tick(self) -> None:
        v = self.teleop.poll(time.monotonic())
        if v is not None:
            if v.is_zero:
                self.get_logger().warn(f'no joy message for {self.teleop.config.joy_timeout:g} s: stopped')
            self.publish_velocity(v)

    def publish_velocity(self, v: Velocity) -> None:
        self.output.publish_velocity(v)

    def publish_pose(self, p: BodyPose) -> None:
        self.output.publish_pose(p)

    def _call(self, service: str) -> None:
        name, _, gait = service.partition(' ')
        client = self._set_gait if name == 'set_gait' else self._triggers[name]
        if not client.service_is_ready():
            self.get_logger().warn(f'{service}: {client.srv_name} not available')
            return
        request = SetGait.Request(gait=gait) if name == 'set_gait' else Trigger.Request()
        future = client.call_async(request)

        def done(f):
            try:
                res = f.result()
            except Exception as exc:  # noqa: BLE001 - logged, the node goes on
                self.get_logger().warn(f'{service}: failed: {exc}')
                return
            self.get_logger().info(f'{service}: {"ok" if res.success else "REFUSED"}'
                                   + (f': {res.message}' if res.message else ''))
        future.add_done_callback(done)


def main(args=None) -> int:
    return run_node(TeleopJoy, args=args, refused=[((FileNotFoundError, ValueError), '')], program='teleop_joy')


if __name__ == '__main__':
    sys.exit(main())
