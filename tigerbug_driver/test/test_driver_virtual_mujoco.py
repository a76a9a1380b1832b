"""virtual_tigerbug on its default physics (MuJoCo), over real DDS and a real pseudo-terminal,
driven by the real ssc32_driver: the foot contacts and forces, the ground-truth joints, the IMU
from the physics; relaxed servos (the driver's relax, P0) are "powered down", not a fall; a body
pushed off its support (all but two legs lifted) tips over and the fall is reported."""
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger
from tigerbug_msgs.msg import FootContacts

from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import JOINT_NAMES, STANDING_ANGLES
from tigerbug.sim import ROBOT_MASS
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
    link = str(tmp_path / 'ssc32')
    env = ros_domain.env()
    vt = NodeProcess.ros_run('tigerbug_driver', 'virtual_tigerbug', [
        '--ros-args', '-p', f'port_link:={link}', '-p', 'seed:=3', '-p', 'diagnostics_period:=0.2'],
        env=env)
    procs = [vt]
    try:
        vt.wait_for_output(r'virtual TigerBug: SSC-32 emulator.*physics mujoco', 60)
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


def test_contacts_forces_truth_relax_and_a_fall_on_the_physics_model(robot):
    vt, drv, probe = robot
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    contacts = probe.subscribe(FootContacts, 'foot_contacts', qos_profile_sensor_data)
    truth = probe.subscribe(JointState, 'ground_truth/joint_states')
    imu = probe.subscribe(Imu, 'imu', qos_profile_sensor_data)
    diag = probe.subscribe(DiagnosticArray, 'diagnostics')
    pub = probe.publisher(JointState, 'joint_targets')
    # until the first pose the limp body lies on its belly
    assert probe.wait_for(lambda: len(odom) > 30 and body_status(diag) is not None, 30)
    assert 'channels off' in body_status(diag).message
    assert odom[-1].pose.pose.position.z < 0.045

    # stand: six feet carry the weight; the truth shows the joints near the command
    deadline = time.monotonic() + 30
    while not (odom and odom[-1].pose.pose.position.z > 0.095):
        assert time.monotonic() < deadline, 'the body never stood up'
        publish_for(probe, pub, STANDING_ANGLES, 0.2)
    publish_for(probe, pub, STANDING_ANGLES, 1.0)
    c = contacts[-1]
    assert list(c.contact) == [True] * 6 and c.header.frame_id == 'base_link'
    assert sum(c.force) == pytest.approx(ROBOT_MASS * 9.80665, rel=0.05)
    j = truth[-1]
    assert list(j.name) == list(JOINT_NAMES) and len(j.velocity) == 18 and len(j.effort) == 18
    assert np.abs(np.array(j.position)).max() < 0.03          # sagging a little under the load
    a = imu[-1].linear_acceleration
    assert a.z == pytest.approx(9.80665, abs=0.6) and imu[-1].linear_acceleration_covariance[0] > 0
    diag.clear()
    assert probe.wait_for(lambda: body_status(diag) is not None, 10)
    assert values(body_status(diag))['physics'] == 'mujoco'
    # (the first pose is the SSC-32's snap from lying: the body may bounce off the ground then)
    falls0 = int(values(body_status(diag))['falls'])

    # all but legs 1 and 2 lifted at once: it tips over, a fall is reported
    feet = foot_positions(STANDING_ANGLES)
    feet[2:, 2] += 0.04
    publish_for(probe, pub, inverse_kinematics(feet).angles, 1.5)
    try:
        vt.wait_for_output(rf'FALL #{falls0 + 1}: stability margin (-\d|none)', 10)
    except AssertionError as exc:       # (it failed a few times in full runs only: say what the body did)
        raise AssertionError(
            f'{exc}\nbody status: {values(body_status(diag)) if body_status(diag) else None}'
            f'\nlast odom z: {odom[-1].pose.pose.position.z if odom else None}'
            f'\nlast contacts: {list(contacts[-1].contact) if contacts else None}'
            f'\nlast true joints: {np.round(truth[-1].position, 3).tolist() if truth else None}'
            f'\nssc32_driver output:\n{drv.output}') from None
    diag.clear()
    assert probe.wait_for(lambda: body_status(diag) is not None, 10)
    assert int(values(body_status(diag))['falls']) >= falls0 + 1
    publish_for(probe, pub, STANDING_ANGLES, 1.0)
    diag.clear()
    assert probe.wait_for(lambda: body_status(diag) is not None, 10)
    falls = int(values(body_status(diag))['falls'])

    # relax: every channel P0; the body sinks onto its belly, powered down, no fall
    res = probe.call(Trigger, 'ssc32_driver/relax', Trigger.Request(), timeout=20)
    assert res.success, res.message
    vt.wait_for_output('powered down: every servo relaxed', 10)
    assert probe.wait_for(lambda: odom[-1].pose.pose.position.z < 0.045, 10)
    diag.clear()
    assert probe.wait_for(lambda: body_status(diag) is not None and 'powered down' in body_status(diag).message, 10)
    assert int(values(body_status(diag))['falls']) == falls       # resting is no fall
    # the relax sat the robot down first (the resting pose), so the limp feet may still touch the
    # ground: the belly now carries part of the weight, the feet no longer carry all of it
    assert sum(contacts[-1].force) < 0.9 * ROBOT_MASS * 9.80665, contacts[-1].force

