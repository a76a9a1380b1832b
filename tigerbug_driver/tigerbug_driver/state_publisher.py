"""state_publisher: `robot_description` and the legs' TF from `joint_states`, as robot_state_publisher does.

On a full ROS 2 Jazzy install `tigerbug up` starts the real robot_state_publisher instead; this
node stands in where it is not installed (the PyPI underlay) and publishes the same:

  pub robot_description  std_msgs/String, transient local (late subscribers get it): the URDF
  pub /tf_static         tf2_msgs/TFMessage, transient local: the fixed joints (the feet), once
  pub /tf                tf2_msgs/TFMessage: the moving joints at the positions of each
                         joint_states message (its header stamp; at most ``publish_frequency`` Hz)
  sub joint_states       sensor_msgs/JointState (joints it does not know are ignored, and said once)
  pub diagnostics

Frames are the URDF's link names under ``frame_prefix`` (robot_state_publisher's parameter of the
same name). odom -> base_link is gait_controller's (its leg odometry), not this node's.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from geometry_msgs.msg import TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from tigerbug.config import parameter
from tigerbug.ros.ament import ExecutableNotFound, share_directory
from tigerbug.ros.diagnostics import ERROR, OK, WARN, Diagnostics, status
from tigerbug.ros.frames import FRAME_PREFIX, frame
from tigerbug.ros.main import run_node
from tigerbug.ros.params import ParameterSet, params_of
from tigerbug.tf_tree import KinematicTree

PACKAGE = 'tigerbug_driver'
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


@dataclass(frozen=True)
class StatePublisherParams:
    """state_publisher's parameters (ROS parameters of the same names)."""

    robot_description: str = parameter('', 'the URDF (XML text); empty: the installed '
        'share/tigerbug_driver/urdf/tigerbug.urdf', read_only=True)
    publish_frequency: float = parameter(20.0, 'most /tf messages per second (joint_states faster than this '
        'are thinned out)', min=0.1, max=1000.0)


PARAMS = [
    *params_of(StatePublisherParams),
    FRAME_PREFIX,
]


def installed_urdf() -> Path:
    """share/tigerbug_driver/urdf/tigerbug.urdf (FileNotFoundError if not installed)."""
    try:
        path = share_directory(PACKAGE) / 'urdf' / 'tigerbug.urdf'
    except ExecutableNotFound as exc:
        raise FileNotFoundError(str(exc)) from None
    if not path.is_file():
        raise FileNotFoundError(f'{path} is missing')
    return path


class StatePublisher(Node):
    def __init__(self):
        super().__init__('state_publisher')
        self.params = ParameterSet(self, PARAMS)
        text = self.params.robot_description or installed_urdf().read_text()
        self.tree = KinematicTree.from_urdf(text)
        self.prefix = self.params.frame_prefix
        self._desc = self.create_publisher(String, 'robot_description', LATCHED)
        self._static = self.create_publisher(TFMessage, '/tf_static', LATCHED)
        self._tf = self.create_publisher(TFMessage, '/tf', 100)
        self.create_subscription(JointState, 'joint_states', self._on_joints, 10)
        self._desc.publish(String(data=text))
        self._static.publish(TFMessage(transforms=[self._stamped(t, self.get_clock().now().to_msg())
                                                   for t in self.tree.fixed_transforms()]))
        self._moving = set(self.tree.moving_joints)
        self._last_pub = -1e9
        self._count = self._thinned = self._bad = 0
        self._unknown: set[str] = set()
        self._diag = Diagnostics(self, self._report)
        if self.tree.unsupported:
            self.get_logger().warn(f'joints not published (floating/planar): {self.tree.unsupported}')
        self.get_logger().info(
            f'state_publisher: robot {self.tree.name!r}, {len(self.tree.links)} links, '
            f'{len(self._moving)} moving joints from joint_states, {len(self.tree.fixed_transforms())} fixed '
            f'on /tf_static; frame_prefix {self.prefix!r}')

    def _stamped(self, t, stamp) -> TransformStamped:
        m = TransformStamped()
        m.header.stamp = stamp
        m.header.frame_id = frame(self.prefix, t.parent)
        m.child_frame_id = frame(self.prefix, t.child)
        m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = t.translation
        (m.transform.rotation.x, m.transform.rotation.y, m.transform.rotation.z,
         m.transform.rotation.w) = t.rotation
        return m

    def _on_joints(self, msg: JointState) -> None:
        if len(msg.position) != len(msg.name):
            self._bad += 1
            self.get_logger().warn(f'joint_states with {len(msg.name)} names and {len(msg.position)} '
                                   'positions ignored', throttle_duration_sec=5.0)
            return
        unknown = set(msg.name) - self._moving - self._unknown
        if unknown:
            self._unknown |= unknown
            self.get_logger().warn(f'joint_states names joints the URDF has not (ignored): {sorted(unknown)}')
        now = time.monotonic()
        if now - self._last_pub < 1.0 / self.params.publish_frequency:
            self._thinned += 1
            return
        self._last_pub = now
        stamp = msg.header.stamp
        if stamp.sec == 0 and stamp.nanosec == 0:
            stamp = self.get_clock().now().to_msg()
        edges = self.tree.moving_transforms(dict(zip(msg.name, (float(p) for p in msg.position))))
        if edges:
            self._tf.publish(TFMessage(transforms=[self._stamped(t, stamp) for t in edges]))
            self._count += 1

    def _report(self):
        level, text = OK, f'{self._count} /tf messages'
        if self._count == 0:
            level, text = WARN, 'no joint_states received yet: the legs\' transforms are not published'
        if self._bad:
            level, text = ERROR, f'{self._bad} malformed joint_states ignored'
        return status('state_publisher', level, text, tf_messages=self._count, thinned=self._thinned,
                      malformed=self._bad, unknown_joints=' '.join(sorted(self._unknown)) or 'none',
                      frame_prefix=self.prefix, links=len(self.tree.links))


def main(args=None) -> int:
    return run_node(StatePublisher, args=args, program='state_publisher',
                    refused=[((ValueError, FileNotFoundError), 'cannot load the robot description')])


if __name__ == '__main__':
    sys.exit(main())
