"""state_publisher over real DDS, as robot_state_publisher is used: under a namespace with a
frame_prefix, a late subscriber still gets robot_description and /tf_static (transient local);
/tf from joint_states chains, with /tf_static, to the feet of Eq. A2; a malformed URDF makes it
exit 1 with the reason. tf2_msgs/TFMessage (built in the workspace where the underlay has none) is
the same type as Jazzy's: its RIHS01 hash is Jazzy's."""
import json

import numpy as np
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from tigerbug.body import rotation_rpy, rpy_from_quaternion
from tigerbug.kinematics import foot_positions
from tigerbug.model import JOINT_NAMES
from tigerbug.ros.ament import share_directory
from tigerbug_testing import NodeProcess

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
JAZZY_TFMESSAGE = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'


def test_tfmessage_is_jazzys_type():
    desc = json.loads((share_directory('tf2_msgs') / 'msg' / 'TFMessage.json').read_text())
    hashes = {h['type_name']: h['hash_string'] for h in desc['type_hashes']}
    assert hashes['tf2_msgs/msg/TFMessage'] == JAZZY_TFMESSAGE


def compose(edges, child, root):
    by_child = {e.child_frame_id: e for e in edges}
    r, t = np.eye(3), np.zeros(3)
    while child != root:
        e = by_child[child]
        q, p = e.transform.rotation, e.transform.translation
        er = rotation_rpy(*rpy_from_quaternion(q.x, q.y, q.z, q.w))
        r, t = er @ r, er @ t + np.array([p.x, p.y, p.z])
        child = e.header.frame_id
    return t


def test_description_static_and_moving_transforms_under_a_prefix(ros_domain, ros_probe):
    node = NodeProcess.ros_run('tigerbug_driver', 'state_publisher', [
        '--ros-args', '-r', '__ns:=/robot1', '-p', 'frame_prefix:=robot1/'], env=ros_domain.env())
    try:
        node.wait_for_output('state_publisher: robot', 60)
        ros_probe.spin_for(0.5)                           # subscribe late: transient local must deliver
        desc = ros_probe.subscribe(String, '/robot1/robot_description', LATCHED)
        static = ros_probe.subscribe(TFMessage, '/tf_static', LATCHED)
        tf = ros_probe.subscribe(TFMessage, '/tf', 50)
        assert ros_probe.wait_for(lambda: desc and static, 20), 'no robot_description / tf_static'
        assert '<robot name="tigerbug">' in desc[0].data
        assert {t.child_frame_id for t in static[0].transforms} == {f'robot1/leg{k}_foot' for k in range(1, 7)}
        pub = ros_probe.publisher(JointState, '/robot1/joint_states')
        q = np.random.default_rng(4).uniform(-0.6, 0.6, 18)
        msg = JointState(name=list(JOINT_NAMES), position=[float(v) for v in q])
        msg.header.stamp.sec = 1234
        assert ros_probe.wait_for(lambda: (pub.publish(msg), bool(tf))[1], 20), 'no /tf from joint_states'
        edges = list(tf[-1].transforms) + list(static[0].transforms)
        assert all(e.header.stamp.sec == 1234 for e in tf[-1].transforms)
        assert len(tf[-1].transforms) == 18
        feet = np.array([compose(edges, f'robot1/leg{k}_foot', 'robot1/base_link') for k in range(1, 7)])
        np.testing.assert_allclose(feet, foot_positions(q.reshape(6, 3)), atol=1e-9)
    finally:
        assert node.stop() == 0, node.output


def test_malformed_description_exits_with_the_reason(ros_domain):
    node = NodeProcess.ros_run('tigerbug_driver', 'state_publisher', [
        '--ros-args', '-p', 'robot_description:=<robot><joint name="x"/></robot>'], env=ros_domain.env())
    code = node.proc.wait(30)
    assert code == 1 and "joint 'x' lacks <parent> or <child>" in node.output, node.output
