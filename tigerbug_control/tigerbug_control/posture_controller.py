"""posture_controller: inclinometer + operator offsets -> `body_pose` (thesis 5.2.1, 6.1.3).

Topics (relative names):
  sub imu            sensor_msgs/Imu: orientation = attitude of header.frame_id w.r.t. gravity,
                     sensor-data QoS (best effort: accepts best-effort and reliable publishers,
                     REP-2003). A frame other than base_link is turned into the body's attitude
                     with its mounting: from the URDF (robot_description) if it has that frame,
                     else the imu_mount_roll/pitch/yaw parameters. orientation_covariance[0] == -1,
                     NaN or a zero quaternion: rejected.
  sub robot_description  std_msgs/String (transient local): where the IMU frame sits
  sub gait_state     tigerbug_msgs/GaitState (optional): no integration while resting/rising/sitting
  sub body_pose_cmd  geometry_msgs/Pose: the operator's offset (x, y, z in m; orientation as
                     roll/pitch/yaw). Its roll/pitch are relative to level while leveling is on.
  pub body_pose      geometry_msgs/PoseStamped at `rate_hz`: the posture the gait controller walks
                     with, i.e. tigerbug.body.BodyPose: base_link relative to its neutral pose,
                     expressed in the neutral frame (base_link at zero posture, parallel to the
                     ground under the feet). header.frame_id = `frame_id` (default base_link).
  pub diagnostics    leveling on/off, correction, whether the legs' reach limits it, imu freshness

The leveling core is tigerbug.posture.PostureController: low-pass on the inclinometer, an integral
roll/pitch correction, a rate limit, and a clamp to what the legs can reach with room for strides.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from geometry_msgs.msg import Pose, PoseStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu
from std_msgs.msg import String
from tigerbug_msgs.msg import GaitState

from tigerbug.body import BodyPose, quaternion_from_rpy, rotation_rpy
from tigerbug.config import from_values, parameter
from tigerbug.imu_mount import body_attitude
from tigerbug.posture import PostureController, PostureParams
from tigerbug.ros.convert import body_pose_of, rpy_of
from tigerbug.ros.diagnostics import OK, WARN, Diagnostics, status
from tigerbug.ros.frames import FRAME_PREFIX, frame, unprefixed
from tigerbug.tf_tree import MOVING, KinematicTree
from tigerbug.ros.main import run_node
from tigerbug.ros.params import ParameterSet, params_of
from tigerbug.ros.wire import STAMP_FIELDS, Prefilled


@dataclass(frozen=True)
class PostureNodeParams:
    """posture_controller's own parameters (the leveling's are PostureParams')."""

    hold_unless_standing: bool = parameter(True, 'integrate only while gait_state says standing or walking '
        '(no wind-up while the body rests or rises); without gait_state messages it always integrates')
    rate_hz: float = parameter(50.0, 'body_pose messages per second', min=1.0, max=500.0, read_only=True)
    frame_id: str = parameter('base_link', 'header.frame_id of body_pose (under frame_prefix)', read_only=True)
    base_frame: str = parameter('base_link', 'the body frame (an imu in it needs no mounting)', read_only=True)
    imu_mount_roll: float = parameter(0.0, 'rad: roll of the IMU frame in base_link, for an imu frame the URDF '
        'does not have', min=-3.1416, max=3.1416)
    imu_mount_pitch: float = parameter(0.0, 'rad: pitch of that IMU frame in base_link', min=-1.5708, max=1.5708)
    imu_mount_yaw: float = parameter(0.0, 'rad: yaw of that IMU frame in base_link', min=-3.1416, max=3.1416)
    diagnostics_period: float = parameter(
        1.0, 'seconds between diagnostics messages', min=0.05, max=60.0, read_only=True)


PARAMS = [
    *params_of(PostureParams),
    *params_of(PostureNodeParams),
    FRAME_PREFIX,
]


def _params_from(values: dict) -> PostureParams:
    return from_values(PostureParams, values)


class BodyPoseWire:
    """body_pose as serialized bytes: geometry_msgs/PoseStamped of a BodyPose (set_pose's
    values), header.frame_id ``frame_id``."""

    FIELDS = [*STAMP_FIELDS,
              *((f'pose.position.{a}', 'd') for a in 'xyz'), *((f'pose.orientation.{a}', 'd') for a in 'xyzw')]

    def __init__(self, frame_id: str):
        msg = PoseStamped()
        msg.header.frame_id = frame_id
        self._wire = Prefilled(msg, self.FIELDS)

    def serialized(self, pose: BodyPose, stamp) -> bytes:
        return self._wire.serialized([stamp.sec, stamp.nanosec, float(pose.x), float(pose.y), float(pose.z),
                                      *quaternion_from_rpy(pose.roll, pose.pitch, pose.yaw)])


class PostureControllerNode(Node):
    def __init__(self, **options):
        # options: rclpy's Node options (a composed process gives each node its own cli_args)
        super().__init__('posture_controller', **options)
        self.params = ParameterSet(self, PARAMS, on_change=self._on_params)
        self.core = PostureController(_params_from(self.params.as_dict()))
        self._pub = self.create_publisher(PoseStamped, 'body_pose', 10)
        self._wire = BodyPoseWire(frame(self.params.frame_prefix, self.params.frame_id))
        self.create_subscription(Imu, 'imu', self._on_imu, qos_profile_sensor_data)
        self._tree: KinematicTree | None = None
        self._mounts: dict[str, tuple[object, str]] = {}        # frame -> (R base<-imu, source)
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(String, 'robot_description', self._on_description, latched)
        self.create_subscription(Pose, 'body_pose_cmd', self._on_cmd, 10)
        self.create_subscription(GaitState, 'gait_state', self._on_gait_state, 10)
        self._gait_state: tuple[str, float] | None = None
        self._last_imu: float | None = None
        self._last_tick = time.monotonic()
        self._imu_count = 0
        self._rejected = 0
        self._warned: dict[str, float] = {}
        self.out = None
        self.create_timer(1.0 / self.params.rate_hz, self._tick)
        self._diag = Diagnostics(self, self._report, period=self.params.diagnostics_period)
        self.get_logger().info(f'posture controller: leveling {"on" if self.params.leveling else "off"}, '
                               f'{self.params.rate_hz:g} Hz')

    def _on_params(self, values: dict) -> str | None:
        self.core.configure(_params_from(values))
        self._mounts.clear()            # the mounting parameters may have changed
        return None

    def _on_description(self, msg: String) -> None:
        try:
            self._tree = KinematicTree.from_urdf(msg.data)
        except ValueError as exc:
            self.get_logger().warn(f'robot_description unusable for the imu mounting: {exc}')
            return
        self._mounts.clear()

    def _mount(self, frame_id: str):
        """(R base<-imu, where it came from) for an imu frame id, or (None, reason)."""
        prm = self.params
        name = unprefixed(prm.frame_prefix, frame_id)
        if name in ('', prm.base_frame):
            return None, 'base_link'
        if name in self._mounts:
            return self._mounts[name]
        result = None
        if self._tree is not None:
            try:
                path_joints = self._path_joints(name)
                if any(j.type in MOVING for j in path_joints):
                    result = (None, f'imu frame {frame_id!r} hangs on moving joints of the URDF: '
                                    'its mounting is not fixed')
                else:
                    result = (self._tree.pose_in(name, prm.base_frame)[0], 'the URDF')
            except KeyError:
                pass
        if result is None:
            r = rotation_rpy(prm.imu_mount_roll, prm.imu_mount_pitch, prm.imu_mount_yaw)
            result = (r, 'the imu_mount_* parameters')
            self.get_logger().warn(
                f'imu frame {frame_id!r} is not base_link and not in the URDF: mounted as imu_mount_roll/'
                f'pitch/yaw say ({prm.imu_mount_roll:g}, {prm.imu_mount_pitch:g}, {prm.imu_mount_yaw:g} rad)')
        else:
            self.get_logger().info(f'imu frame {frame_id!r}: mounting from {result[1]}')
        self._mounts[name] = result
        return result

    def _path_joints(self, name: str):
        by_child = {j.child: j for j in self._tree.joints}
        out, link = [], name
        while link != self.params.base_frame:
            j = by_child[link]                 # KeyError: not below base_link
            out.append(j)
            link = j.parent
        return out

    def _on_imu(self, msg: Imu) -> None:
        if msg.orientation_covariance[0] == -1.0:
            self._reject('imu without orientation (orientation_covariance[0] = -1) ignored')
            return
        mount, source = self._mount(msg.header.frame_id)
        try:
            q = msg.orientation
            if not all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)):
                raise ValueError('quaternion is not finite')
            if mount is None and source == 'base_link':
                roll, pitch, _ = rpy_of(q)
            elif mount is None:
                self._reject(f'imu rejected: {source}')
                return
            else:
                roll, pitch, _ = body_attitude((q.x, q.y, q.z, q.w), mount)
        except ValueError as exc:
            self._reject(f'imu rejected: {exc}')
            return
        now = time.monotonic()
        dt = 0.0 if self._last_imu is None else now - self._last_imu
        self._last_imu = now
        self._imu_count += 1
        self.core.update_attitude(roll, pitch, dt)

    def _on_gait_state(self, msg: GaitState) -> None:
        self._gait_state = (msg.state, time.monotonic())

    def _holding(self, now: float) -> bool:
        """The gait controller says the legs are not holding a posture (resting, rising, sitting)."""
        if not self.params.hold_unless_standing or self._gait_state is None:
            return False
        state, stamp = self._gait_state
        return now - stamp < 1.0 and state not in ('standing', 'walking', '')

    def _on_cmd(self, msg: Pose) -> None:
        try:
            pose = body_pose_of(msg)
        except ValueError as exc:
            self._reject(f'body_pose_cmd rejected: {exc}')
            return
        reason = self.core.set_command(pose)
        if reason:
            self._reject(reason)

    def _reject(self, why: str) -> None:
        """Log a rejected message, at most once per 2 s for each kind of problem."""
        self._rejected += 1
        now = time.monotonic()
        if now - self._warned.get(why, -math.inf) >= 2.0:
            self._warned[why] = now
            self.get_logger().warn(why)

    def _tick(self) -> None:
        now = time.monotonic()
        dt, self._last_tick = now - self._last_tick, now
        out = self.core.step(min(max(dt, 0.0), 0.5), hold=self._holding(now))
        self._held = self._holding(now)
        self.out = out
        # serialized bytes, prefilled (tigerbug.ros.wire): no message object converted per tick
        self._pub.publish(self._wire.serialized(out.pose, self.get_clock().now().to_msg()))

    def _report(self):
        out = self.out
        prm = self.params
        att = self.core.attitude
        values = dict(leveling=prm.leveling, limited_by_reach=bool(out and out.limited),
                      correction_roll_deg=f'{math.degrees(self.core.correction[0]):.2f}',
                      correction_pitch_deg=f'{math.degrees(self.core.correction[1]):.2f}',
                      attitude_roll_deg=f'{math.degrees(att[0]):.2f}' if att else 'n/a',
                      attitude_pitch_deg=f'{math.degrees(att[1]):.2f}' if att else 'n/a',
                      imu_messages=self._imu_count, rejected_messages=self._rejected)
        name = 'posture_controller: leveling'
        if not prm.leveling:
            return status(name, OK, 'leveling off: operator offset only', **values)
        if getattr(self, '_held', False):
            return status(name, OK, f'holding the correction while the robot is '
                          f'{self._gait_state[0]}', **values)
        if out is None or not out.imu_fresh:
            return status(name, WARN, 'no fresh inclinometer data (imu): correction held', **values)
        if out.limited:
            wanted = math.degrees(math.hypot(out.wanted.roll - self.core.command.roll,
                                             out.wanted.pitch - self.core.command.pitch))
            return status(name, WARN, f'leveling limited by the legs\' reach: correction '
                          f'{math.degrees(math.hypot(*self.core.correction)):.1f} deg, '
                          f'attitude {math.degrees(math.hypot(*att)):.1f} deg off level'
                          f' (wanted {wanted:.1f})', **values)
        return status(name, OK, f'level within {math.degrees(math.hypot(*att)):.2f} deg', **values)


def main(args=None) -> int:
    return run_node(PostureControllerNode, args=args)


if __name__ == '__main__':
    sys.exit(main())
