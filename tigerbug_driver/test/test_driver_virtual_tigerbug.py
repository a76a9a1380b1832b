"""virtual_tigerbug over real DDS and a real pseudo-terminal, driven by the real ssc32_driver:
lies on the ground until the first pose, stands up, reports attitude on a slope, odom, imu,
diagnostics, and reports a fall."""
import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState

from tigerbug.body import rpy_from_quaternion
from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import JOINT_NAMES, STANDING_ANGLES
from tigerbug_testing import NodeProcess


def body_status(diag):
    for arr in reversed(diag):
        for s in arr.status:
            if s.name == 'virtual_tigerbug: body':
                return s
    return None


def values(s):
    return {kv.key: kv.value for kv in s.values}


@pytest.fixture
def robot(ros_domain, ros_probe, tmp_path):
    """virtual_tigerbug (10 deg slope about y) + ssc32_driver on its pty."""
    link = str(tmp_path / 'ssc32')
    env = ros_domain.env()
    vt = NodeProcess.ros_run('tigerbug_driver', 'virtual_tigerbug', [
        '--ros-args', '-p', f'port_link:={link}', '-p', 'physics:=kinematic', '-p', 'slope_pitch:=0.17453292519943295',
        '-p', 'imu_noise_stddev:=0.001', '-p', 'seed:=7', '-p', 'diagnostics_period:=0.2'], env=env)
    procs = [vt]
    try:
        vt.wait_for_output(r'virtual TigerBug: SSC-32 emulator', 60)
        drv = NodeProcess.ros_run('tigerbug_driver', 'ssc32_driver', ['--ros-args', '-p', f'port:={link}'],
                                  env=env)
        procs.append(drv)
        drv.wait_for_output(r'connected to SSC32', 60)
        yield vt, drv, ros_probe
    finally:
        codes = [p.stop() for p in reversed(procs)]
    assert codes == [0] * len(procs), [p.output for p in procs]


def publish_for(probe, pub, angles, seconds):
    msg = JointState(name=list(JOINT_NAMES), position=[float(a) for a in np.asarray(angles).reshape(18)])
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        msg.header.stamp = probe.node.get_clock().now().to_msg()
        pub.publish(msg)
        probe.spin_for(0.02)


def stand(probe, pub, odom, timeout=30.0):
    """Send the standing pose until the odometry shows the body up (discovery takes a moment)."""
    msg = JointState(name=list(JOINT_NAMES), position=[0.0] * 18)
    deadline = time.monotonic() + timeout
    while not (odom and odom[-1].pose.pose.position.z > 0.09):
        assert time.monotonic() < deadline, 'the body never stood up'
        pub.publish(msg)
        probe.spin_for(0.05)
    publish_for(probe, pub, STANDING_ANGLES, 0.5)


def test_lies_until_the_first_pose_then_stands_on_the_slope(robot):
    vt, drv, probe = robot
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    imu = probe.subscribe(Imu, 'imu', qos_profile_sensor_data)     # best effort, as published
    diag = probe.subscribe(DiagnosticArray, 'diagnostics')
    assert probe.wait_for(lambda: len(odom) > 5 and body_status(diag) is not None, 30)
    s = body_status(diag)
    assert 'lying on the ground' in s.message and 'channels off' in s.message
    assert odom[-1].pose.pose.position.z == pytest.approx(0.03 * math.cos(math.radians(10)), abs=1e-3)
    assert odom[-1].header.frame_id == 'odom' and odom[-1].child_frame_id == 'base_link'

    pub = probe.publisher(JointState, 'joint_targets')
    stand(probe, pub, odom)
    diag.clear()
    assert probe.wait_for(lambda: body_status(diag) is not None, 10)
    s = body_status(diag)
    assert s.level == b'\x00' and 'standing on 6 feet' in s.message, s.message
    assert values(s)['contacts'] == '111111' and values(s)['falls'] == '0'
    vt.wait_for_output('first pose received', 5)
    # standing on a 10 deg slope: the foot 0.106 m below the hip along the ground's normal
    p = odom[-1].pose.pose
    assert p.position.z == pytest.approx(0.106 * math.cos(math.radians(10)) , abs=2e-3)
    roll, pitch, _ = rpy_from_quaternion(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
    assert pitch == pytest.approx(math.radians(10), abs=2e-3) and abs(roll) < 2e-3
    # the inclinometer reads the slope (noise 1 mrad)
    n = len(imu)
    assert probe.wait_for(lambda: len(imu) > n + 20, 10)
    pitches = [rpy_from_quaternion(m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w)[1]
               for m in imu[-20:]]
    assert np.mean(pitches) == pytest.approx(math.radians(10), abs=2e-3)
    assert np.std(pitches) > 0                               # noisy, as configured
    m = imu[-1]
    assert m.header.frame_id == 'base_link' and m.orientation_covariance[0] == pytest.approx(1e-6)
    # specific force: gravity's reaction seen from the tilted body (the accelerometer is noisy,
    # imu_accel_stddev: the mean of 20 readings)
    az = np.mean([r.linear_acceleration.z for r in imu[-20:]])
    ax = np.mean([r.linear_acceleration.x for r in imu[-20:]])
    assert az == pytest.approx(9.80665 * math.cos(math.radians(10)), abs=0.08)
    assert ax == pytest.approx(-9.80665 * math.sin(math.radians(10)), abs=0.08)


def test_moving_the_body_over_the_feet_moves_the_odometry(robot):
    vt, drv, probe = robot
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    pub = probe.publisher(JointState, 'joint_targets')
    stand(probe, pub, odom)
    start = odom[-1].pose.pose.position
    # all six feet 20 mm back in base_link: the body moves 20 mm forward along the slope
    feet = foot_positions(STANDING_ANGLES)
    feet[:, 0] -= 0.02
    publish_for(probe, pub, inverse_kinematics(feet).angles, 1.5)
    end = odom[-1].pose.pose.position
    along = math.hypot(end.x - start.x, end.z - start.z)
    # the SSC-32's 1 us steps put each foot within ~1 mm
    assert along == pytest.approx(0.02, abs=0.002)
    assert end.x > start.x and end.z < start.z              # forward is downhill on this slope


def test_a_fall_is_reported(robot):
    vt, drv, probe = robot
    diag = probe.subscribe(DiagnosticArray, 'diagnostics')
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    pub = probe.publisher(JointState, 'joint_targets')
    stand(probe, pub, odom)
    feet = foot_positions(STANDING_ANGLES)
    feet[[0, 1, 2, 5], 2] += 0.03                  # only legs 4 and 5 on the ground
    publish_for(probe, pub, inverse_kinematics(feet).angles, 1.5)
    vt.wait_for_output(r'FALL #1: stability margin -\d', 10)
    diag.clear()
    assert probe.wait_for(lambda: body_status(diag) is not None, 10)
    s = body_status(diag)
    assert int(values(s)['falls']) >= 1 and values(s)['last_fall_margin_m'].startswith('-')
    assert s.level in (b'\x01', b'\x02')


def test_a_removed_port_link_is_noticed_and_log_lines_read_as_numbers(robot, tmp_path):
    import os
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    vt, drv, probe = robot
    diags = probe.subscribe(DiagnosticArray, 'diagnostics')
    os.unlink(tmp_path / 'ssc32')
    vt.wait_for_output(r'port link .* was removed', 20)
    link_status = lambda: [s for d in diags for s in d.status if s.name == 'virtual_tigerbug: link']  # noqa: E731
    assert probe.wait_for(lambda: link_status() and link_status()[-1].level == DiagnosticStatus.ERROR, 10)
    assert 'removed' in link_status()[-1].message
    drv.wait_for_output(r'went away|link lost|No such file', 20)       # and the driver sees it too
    for out in (vt.output, drv.output):
        assert 'np.int64' not in out and 'inf mm' not in out
