"""posture_controller: inclinometer + operator offsets -> `body_pose` (thesis 5.2.1, 6.1.3).

Topics (relative names):
  sub imu            sensor_msgs/Imu: orientation = body attitude w.r.t. gravity (roll, pitch used;
                     orientation_covariance[0] == -1, NaN or a zero quaternion: rejected)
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

from geometry_msgs.msg import Pose, PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import Imu
from tigerbug_msgs.msg import GaitState

from tigerbug.body import BodyPose, quaternion_from_rpy, rpy_from_quaternion
from tigerbug.posture import PostureController, PostureParams
from tigerbug.ros.diagnostics import OK, WARN, Diagnostics, status
from tigerbug.ros.frames import FRAME_PREFIX, frame
from tigerbug.ros.main import run_node
from tigerbug.ros.params import Param, ParameterSet

_D = PostureParams()
PARAMS = [
    Param('leveling', True, 'keep the body parallel to the horizontal from the inclinometer (6.1.3)'),
    Param('gain', _D.gain, 'integral gain of the roll/pitch correction, 1/s', min=0.0, max=50.0),
    Param('filter_time_constant', _D.filter_time_constant, 'inclinometer low-pass time constant, s',
          min=0.0, max=10.0),
    Param('max_rate', _D.max_rate, 'rate limit of the output roll/pitch/yaw, rad/s', min=0.001, max=10.0),
    Param('max_linear_rate', _D.max_linear_rate, 'rate limit of the output translation, m/s',
          min=0.0001, max=5.0),
    Param('max_tilt', _D.max_tilt, 'bound of the roll and of the pitch correction, rad', min=0.0, max=1.0),
    Param('reach_margin', _D.reach_margin, 'm of stride (x and y) every foot must keep reachable',
          min=0.0, max=0.1),
    Param('imu_timeout', _D.imu_timeout, 's after which an attitude is too old to level on',
          min=0.01, max=60.0),
    Param('hold_unless_standing', True, 'integrate only while gait_state says standing or walking '
          '(no wind-up while the body rests or rises); without gait_state messages it always integrates'),
    Param('rate_hz', 50.0, 'body_pose messages per second', min=1.0, max=500.0, read_only=True),
    Param('frame_id', 'base_link', 'header.frame_id of body_pose (under frame_prefix)', read_only=True),
    FRAME_PREFIX,
    Param('diagnostics_period', 1.0, 'seconds between diagnostics messages', min=0.05, max=60.0,
          read_only=True),
]


def _params_from(values: dict) -> PostureParams:
    return PostureParams(**{k: values[k] for k in PostureParams.__dataclass_fields__})


def _rpy(q) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a geometry_msgs quaternion; ValueError if NaN/inf or zero."""
    vals = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in vals):
        raise ValueError('quaternion is not finite')
    return rpy_from_quaternion(*vals)


class PostureControllerNode(Node):
    def __init__(self):
        super().__init__('posture_controller')
        self.params = ParameterSet(self, PARAMS, on_change=self._on_params)
        self.core = PostureController(_params_from(self.params.as_dict()))
        self._pub = self.create_publisher(PoseStamped, 'body_pose', 10)
        self.create_subscription(Imu, 'imu', self._on_imu, 10)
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
        return None

    def _on_imu(self, msg: Imu) -> None:
        if msg.orientation_covariance[0] == -1.0:
            self._reject('imu without orientation (orientation_covariance[0] = -1) ignored')
            return
        try:
            roll, pitch, _ = _rpy(msg.orientation)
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
            roll, pitch, yaw = _rpy(msg.orientation)
        except ValueError as exc:
            self._reject(f'body_pose_cmd rejected: {exc}')
            return
        reason = self.core.set_command(BodyPose(msg.position.x, msg.position.y, msg.position.z,
                                                roll, pitch, yaw))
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
        msg = PoseStamped()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame(self.params.frame_prefix, self.params.frame_id)
        p = out.pose
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p.x, p.y, p.z
        (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
         msg.pose.orientation.w) = quaternion_from_rpy(p.roll, p.pitch, p.yaw)
        self._pub.publish(msg)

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
