"""What every TigerBug teleop publishes, in one place for teleop_keyboard and teleop_joy:
`cmd_vel` (Twist, or TwistStamped with `cmd_vel_stamped`) and `body_pose_cmd` (Pose, transient
local: a posture controller that starts later still gets the last pose; such a publisher also
matches volatile subscribers)."""
from __future__ import annotations

from typing import Callable

from geometry_msgs.msg import Pose, Twist, TwistStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from tigerbug.body import BodyPose
from tigerbug.ros.convert import set_pose

from .keymap import Velocity

_POSE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


class TeleopOutput:
    """The teleop's two publishers on ``node``; ``frame_id()`` gives a stamped command's frame
    (read at each message: the node's frame parameters may change at run time)."""

    def __init__(self, node: Node, stamped: bool, frame_id: Callable[[], str]):
        self._node = node
        self.stamped = stamped
        self._frame_id = frame_id
        self.cmd_vel = node.create_publisher(TwistStamped if stamped else Twist, 'cmd_vel', 10)
        self.pose = node.create_publisher(Pose, 'body_pose_cmd', _POSE_QOS)

    def publish_velocity(self, v: Velocity) -> None:
        twist = Twist()
        twist.linear.x, twist.linear.y, twist.angular.z = v.x, v.y, v.yaw
        if self.stamped:
            msg = TwistStamped(twist=twist)
            msg.header.stamp = self._node.get_clock().now().to_msg()
            msg.header.frame_id = self._frame_id()
            self.cmd_vel.publish(msg)
        else:
            self.cmd_vel.publish(twist)

    def publish_pose(self, p: BodyPose) -> None:
        msg = Pose()
        set_pose(msg, p)
        self.pose.publish(msg)
