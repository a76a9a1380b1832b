"""teleop_joy and gait_controller over real DDS, both with cmd_vel_stamped (TwistStamped): Joy
messages from a best-effort publisher (as the joy node's sensor-data QoS) walk the robot only
while the deadman is held; its release stops it; the gait button switches the gait through the
real service. The controller refuses a stale TwistStamped with the reason, and reports a
publisher of the other type (Twist) on cmd_vel."""
import sys

from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState, Joy
from geometry_msgs.msg import TwistStamped
from tigerbug_msgs.msg import GaitState

from tigerbug_testing import NodeProcess

DEADMAN, GAIT = 4, 3          # joy_xbox.yaml: LB, Y
TWIST_TALKER = (
    "import rclpy; from geometry_msgs.msg import Twist\n"
    "rclpy.init(); n = rclpy.create_node('twist_talker'); p = n.create_publisher(Twist, 'cmd_vel', 10)\n"
    "n.create_timer(0.1, lambda: p.publish(Twist()))\n"
    "try:\n    rclpy.spin(n)\nexcept BaseException:\n    pass\n")


def joy(forward=0.0, buttons=()):
    b = [0] * 11
    for i in buttons:
        b[i] = 1
    return Joy(axes=[0.0, forward, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], buttons=b)


def test_joystick_walks_with_the_deadman_and_stamped_cmd_vel_is_checked(ros_domain, ros_probe):
    env = ros_domain.env()
    gait = NodeProcess.ros_run('tigerbug_control', 'gait_controller', [
        '--ros-args', '-p', 'cmd_vel_stamped:=true', '-p', 'stand_time:=0.5', '-p', 'startup_hold:=0.1'], env=env)
    teleop = NodeProcess.ros_run('tigerbug_teleop', 'teleop_joy', [
        '--ros-args', '-p', 'mapping:=xbox', '-p', 'cmd_vel_stamped:=true', '-p', 'max_linear_speed:=0.05'], env=env)
    try:
        states = ros_probe.subscribe(GaitState, 'gait_state', 200)
        ros_probe.subscribe(JointState, 'joint_targets')   # a subscriber: the controller stands up
        twists = ros_probe.subscribe(TwistStamped, 'cmd_vel')
        pub = ros_probe.publisher(Joy, 'joy', qos_profile_sensor_data)
        teleop.wait_for_output('teleop_joy: mapping xbox', 60)
        assert ros_probe.wait_for(lambda: states and states[-1].state == 'standing', 60), gait.output

        def send(msg, seconds):
            end = ros_probe.node.get_clock().now().nanoseconds + int(seconds * 1e9)
            while ros_probe.node.get_clock().now().nanoseconds < end:
                pub.publish(msg)
                ros_probe.spin_for(0.05)

        send(joy(1.0), 1.0)                                # stick pushed, no deadman: nothing
        assert not [t for t in twists if t.twist.linear.x != 0.0]
        assert states[-1].state == 'standing'
        send(joy(1.0, [DEADMAN]), 2.0)                     # held: walks
        assert ros_probe.wait_for(lambda: states[-1].vx > 0.02, 10), states[-1]
        assert twists[-1].header.frame_id == 'base_link' and twists[-1].twist.linear.x == 0.05
        n = len(twists)
        send(joy(1.0), 1.5)                                # released: one stop, the walk ends
        after = [t.twist.linear.x for t in twists[n:]]
        while after and after[0] == 0.05:                 # sent before the release, still in flight
            after.pop(0)
        assert after == [0.0], [t.twist.linear.x for t in twists[n:]]
        assert ros_probe.wait_for(lambda: states[-1].state == 'standing', 10)
        send(joy(0.0, [DEADMAN]), 0.2)
        send(joy(0.0, [DEADMAN, GAIT]), 0.3)               # next gait: ripple, through set_gait
        assert ros_probe.wait_for(lambda: states[-1].gait == 'ripple', 10), teleop.output
        teleop.wait_for_output('set_gait ripple: ok', 10)

        # a stale TwistStamped is refused with the reason; a Twist publisher is reported
        stale = TwistStamped()
        stale.twist.linear.x = 0.05
        stale.header.stamp.sec = 1
        stamped = ros_probe.publisher(TwistStamped, 'cmd_vel')
        # (Fast DDS allows one type per topic in a process: the Twist publisher is a process of its own)
        talker = NodeProcess([sys.executable, '-c', TWIST_TALKER], env=env, name='twist_talker')
        try:
            for _ in range(20):
                stamped.publish(stale)
                ros_probe.spin_for(0.05)
            gait.wait_for_output(r'cmd_vel \(TwistStamped\) refused: stamped [\d.]+ s ago, older than 0.5 s', 10)
            gait.wait_for_output(r'/twist_talker \(geometry_msgs/msg/Twist\) publishes cmd_vel of another type', 10)
        finally:
            talker.stop()
        assert states[-1].vx == 0.0
    finally:
        codes = [teleop.stop(), gait.stop()]
    assert codes == [0, 0], teleop.output + gait.output
