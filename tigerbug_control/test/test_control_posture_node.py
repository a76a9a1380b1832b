"""posture_controller over real DDS: integrates the inclinometer's tilt into a counter-rotation,
rate limited, stops at the legs' reach and says so; leveling off = the operator's offset; bad
input rejected with a log, never a crash or a NaN."""
import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseStamped
from sensor_msgs.msg import Imu

from tigerbug.body import BodyPose, quaternion_from_rpy, rpy_from_quaternion
from tigerbug.posture import Reach
from tigerbug_testing import NodeProcess


def start(ros_domain, *params):
    args = ['--ros-args']
    for p in params:
        args += ['-p', p]
    node = NodeProcess.ros_run('tigerbug_control', 'posture_controller', args, env=ros_domain.env())
    node.wait_for_output('posture controller', 60)
    return node


def imu_msg(roll, pitch, quat=None):
    m = Imu()
    m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = quat or quaternion_from_rpy(roll, pitch, 0.0)
    return m


def pose_of(msg: PoseStamped) -> BodyPose:
    o = msg.pose.orientation
    r, p, y = rpy_from_quaternion(o.x, o.y, o.z, o.w)
    return BodyPose(msg.pose.position.x, msg.pose.position.y, msg.pose.position.z, r, p, y)


def leveling_status(diag):
    for arr in reversed(diag):
        for s in arr.status:
            if s.name == 'posture_controller: leveling':
                return s
    return None


def feed(probe, pub, msg_fn, seconds):
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        pub.publish(msg_fn())
        probe.spin_for(0.02)


def test_counter_rotates_a_tilt_until_the_legs_cannot(ros_domain, ros_probe):
    node = start(ros_domain, 'max_rate:=0.5', 'diagnostics_period:=0.2')
    try:
        out = ros_probe.subscribe(PoseStamped, 'body_pose')
        diag = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
        imu = ros_probe.publisher(Imu, 'imu')
        assert ros_probe.wait_for(lambda: len(out) > 3, 20)
        assert out[-1].header.frame_id == 'base_link'
        # open loop: a body that stays pitched 10 deg whatever the correction -> the integral runs
        # on until the reach clamp stops it
        feed(ros_probe, imu, lambda: imu_msg(0.0, math.radians(10)), 2.5)
        poses = [pose_of(m) for m in out]
        pitches = [p.pitch for p in poses]
        assert pitches[-1] < -math.radians(10)                # past the level pose: it integrates
        assert all(b <= a + 1e-9 for a, b in zip(pitches, pitches[1:]))   # monotonic, no jumps
        assert all(abs(b - a) <= 0.5 * 0.1 for a, b in zip(pitches, pitches[1:]))
        reach = Reach()
        assert all(reach.ok(p) for p in poses)
        diag.clear()
        assert ros_probe.wait_for(lambda: leveling_status(diag) is not None, 10)
        s = leveling_status(diag)
        assert s.level == b'\x01' and "limited by the legs' reach" in s.message, s.message
    finally:
        assert node.stop() == 0


def test_leveling_off_passes_the_operator_offset(ros_domain, ros_probe):
    node = start(ros_domain, 'leveling:=false', 'diagnostics_period:=0.2')
    try:
        out = ros_probe.subscribe(PoseStamped, 'body_pose')
        diag = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
        imu = ros_probe.publisher(Imu, 'imu')
        cmd = ros_probe.publisher(Pose, 'body_pose_cmd')
        want = Pose()
        want.position.z = 0.01
        (want.orientation.x, want.orientation.y, want.orientation.z,
         want.orientation.w) = quaternion_from_rpy(0.05, 0.0, 0.1)

        def both():
            cmd.publish(want)
            return imu_msg(0.0, math.radians(10))
        assert ros_probe.wait_for(lambda: len(out) > 3, 20)
        feed(ros_probe, imu, both, 3.0)
        p = pose_of(out[-1])
        assert (p.z, p.roll, p.pitch, p.yaw) == pytest.approx((0.01, 0.05, 0.0, 0.1), abs=1e-6)
        assert ros_probe.wait_for(lambda: leveling_status(diag) is not None, 10)
        assert 'leveling off' in leveling_status(diag).message
    finally:
        assert node.stop() == 0


def test_bad_input_is_rejected(ros_domain, ros_probe):
    node = start(ros_domain)
    try:
        out = ros_probe.subscribe(PoseStamped, 'body_pose')
        imu = ros_probe.publisher(Imu, 'imu')
        cmd = ros_probe.publisher(Pose, 'body_pose_cmd')
        assert ros_probe.wait_for(lambda: len(out) > 3, 20)
        feed(ros_probe, imu, lambda: imu_msg(0, 0, (math.nan, 0.0, 0.0, 1.0)), 0.5)
        node.wait_for_output('imu rejected: quaternion is not finite', 10)
        feed(ros_probe, imu, lambda: imu_msg(0, 0, (0.0, 0.0, 0.0, 0.0)), 0.5)
        node.wait_for_output('imu rejected: quaternion is zero', 10)
        no_orientation = imu_msg(0.0, 0.3)
        no_orientation.orientation_covariance[0] = -1.0
        feed(ros_probe, imu, lambda: no_orientation, 0.5)
        node.wait_for_output(r'orientation_covariance\[0\] = -1', 10)
        bad = Pose()
        bad.position.x = math.inf
        feed(ros_probe, cmd, lambda: bad, 0.5)
        node.wait_for_output('body_pose_cmd with non-finite values ignored', 10)
        n = len(out)
        assert ros_probe.wait_for(lambda: len(out) > n + 5, 10)          # still publishing
        p = pose_of(out[-1])
        assert p.is_finite() and p == BodyPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert node.proc.poll() is None
    finally:
        assert node.stop() == 0


def mounted_imu(yaw_mount, frame_id, roll=0.0, pitch=0.17453292519943295):
    """The reading of an IMU mounted at yaw ``yaw_mount`` on a body at ``roll``, ``pitch`` (10 deg)."""
    from tigerbug.body import rotation_rpy, rpy_from_rotation
    r_wi = rotation_rpy(roll, pitch, 0.0) @ rotation_rpy(0.0, 0.0, yaw_mount)
    m = imu_msg(0, 0, quaternion_from_rpy(*rpy_from_rotation(r_wi)))
    m.header.frame_id = frame_id
    return m


def test_best_effort_imu_mounted_rotated_by_parameter_or_urdf(ros_domain, ros_probe):
    """A sensor-data QoS (best effort) IMU publisher is heard; its frame's mounting turns its
    reading into the body's attitude: the pitched body is levelled in pitch, not in roll."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from std_msgs.msg import String
    node = start(ros_domain, 'imu_mount_yaw:=1.5708', 'frame_prefix:=bug/')
    try:
        out = ros_probe.subscribe(PoseStamped, 'body_pose')
        imu = ros_probe.publisher(Imu, 'imu', qos_profile_sensor_data)
        assert ros_probe.wait_for(lambda: len(out) > 3 and imu.get_subscription_count() > 0, 20)
        assert out[-1].header.frame_id == 'bug/base_link'
        # 1: frame imu_link, not in any URDF: mounted as the parameters say (yaw 90 deg)
        feed(ros_probe, imu, lambda: mounted_imu(math.pi / 2, 'bug/imu_link'), 1.5)
        p1 = pose_of(out[-1])
        assert p1.pitch < -math.radians(2) and abs(p1.roll) < math.radians(0.5), p1
        # 2: the URDF says where imu2 sits (yaw -90 deg): that mounting is used for it
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             reliability=ReliabilityPolicy.RELIABLE)
        desc = ros_probe.publisher(String, 'robot_description', latched)
        desc.publish(String(data='<robot name="r"><link name="base_link"/><link name="imu2"/>'
                                 '<joint name="imu_joint" type="fixed"><parent link="base_link"/>'
                                 '<child link="imu2"/><origin xyz="0 0 0.02" rpy="0 0 -1.5708"/></joint></robot>'))
        ros_probe.spin_for(1.0)
        # the body now rolled 10 deg (level in pitch): levelled in roll
        feed(ros_probe, imu, lambda: mounted_imu(-math.pi / 2, 'bug/imu2', math.radians(10), 0.0), 1.5)
        p2 = pose_of(out[-1])
        assert p2.roll < -math.radians(2) and abs(p2.pitch - p1.pitch) < math.radians(1.5), (p1, p2)
        assert "imu frame 'bug/imu2': mounting from the URDF" in node.output
    finally:
        assert node.stop() == 0
