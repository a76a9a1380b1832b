"""Leveling through the whole chain over DDS (6.1.3): posture_controller -> gait_controller ->
ssc32_driver -> pty -> virtual_tigerbug (inclinometer) -> posture_controller.

On a 10 deg slope with leveling on, the body's attitude (the virtual robot's ground truth, `odom`)
converges to within 1 deg of level and stays there, standing and walking; with leveling off it goes
back to the slope's 10 deg (on the physics model, virtual_tigerbug's default physics:=mujoco). On
17 deg the legs cannot reach level: it levels part of the way, the diagnostics say it is limited by
the legs' reach, and no commanded joint ever leaves Table 1 (on the kinematic body, whose stance
height and reach are exact).
"""
import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from tigerbug_msgs.msg import GaitState

from tigerbug.body import rpy_from_quaternion
from tigerbug.model import JOINT_NAMES, TIGERBUG
from tigerbug_testing import NodeProcess


def tilt_deg(msg: Odometry) -> float:
    o = msg.pose.pose.orientation
    roll, pitch, _ = rpy_from_quaternion(o.x, o.y, o.z, o.w)
    return math.degrees(math.hypot(roll, pitch))


def find_status(diag, name):
    for arr in reversed(diag):
        for s in arr.status:
            if s.name == name:
                return s
    return None


def values(s):
    return {kv.key: kv.value for kv in s.values}


@pytest.fixture
def chain(ros_domain, ros_probe, tmp_path, request):
    slope_pitch, physics = request.param
    link = str(tmp_path / 'ssc32')
    env = ros_domain.env()
    procs = []
    try:
        vt = NodeProcess.ros_run('tigerbug_driver', 'virtual_tigerbug', [
            '--ros-args', '-p', f'port_link:={link}', '-p', f'slope_pitch:={slope_pitch!r}',
            '-p', f'physics:={physics}',
            '-p', 'imu_noise_stddev:=0.003', '-p', 'diagnostics_period:=0.25'], env=env)
        procs.append(vt)
        vt.wait_for_output('virtual TigerBug: SSC-32 emulator', 60)
        procs.append(NodeProcess.ros_run('tigerbug_driver', 'ssc32_driver',
                                         ['--ros-args', '-p', f'port:={link}'], env=env))
        procs.append(NodeProcess.ros_run('tigerbug_control', 'gait_controller', [], env=env))
        procs.append(NodeProcess.ros_run('tigerbug_control', 'posture_controller',
                                         ['--ros-args', '-p', 'diagnostics_period:=0.25'], env=env))
        yield vt, ros_probe
    finally:
        codes = [p.stop() for p in reversed(procs)]
    assert all(c == 0 for c in codes), '\n'.join(p.output[-2000:] for p in procs)


def hold(probe, seconds, pub=None, cmd=None):
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        if pub is not None:
            pub.publish(cmd)
        probe.spin_for(0.05)


def set_leveling(probe, on: bool):
    req = SetParameters.Request()
    req.parameters = [Parameter(name='leveling', value=ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                                      bool_value=on))]
    res = probe.call(SetParameters, 'posture_controller/set_parameters', req, timeout=20)
    assert res.results[0].successful


@pytest.mark.parametrize('chain', [(math.radians(10), 'mujoco')], indirect=True)   # the physics model
def test_levels_on_a_10_degree_slope_standing_and_walking(chain):
    vt, probe = chain
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    states = probe.subscribe(GaitState, 'gait_state', qos=100)
    diag = probe.subscribe(DiagnosticArray, 'diagnostics')
    assert probe.wait_for(lambda: states and states[-1].state == 'standing' and odom
                          and odom[-1].pose.pose.position.z > 0.09, 60)
    # converges within 1 deg (the integral loop takes ~1-2 s; generous for a loaded machine)
    t0 = time.monotonic()
    assert probe.wait_for(lambda: tilt_deg(odom[-1]) < 1.0, 30), tilt_deg(odom[-1])
    print(f'\n10 deg slope: within 1 deg of level {time.monotonic() - t0:.1f} s after standing')
    # settled: the last second of odom (50 Hz) all within 1 deg (the first crossing may still be
    # on the way through; under load the loop's ticks bunch up), then it must stay there
    assert probe.wait_for(lambda: len(odom) > 50 and max(tilt_deg(m) for m in odom[-50:]) < 1.0, 30), \
        max(tilt_deg(m) for m in odom[-50:])
    print(f'settled {time.monotonic() - t0:.1f} s after standing')
    n = len(odom)
    hold(probe, 3.0)
    standing = [tilt_deg(m) for m in odom[n:]]
    assert standing and max(standing) < 1.0, max(standing)
    print(f'standing 3 s: tilt max {max(standing):.3f} deg, last {standing[-1]:.3f} deg')
    s = find_status(diag, 'posture_controller: leveling')
    assert s is not None and s.level == b'\x00' and values(s)['limited_by_reach'] == 'False'

    # walking forward, uphill or down, the body stays level
    cmd = Twist()
    cmd.linear.x = 0.02
    n = len(odom)
    start = odom[-1].pose.pose.position
    hold(probe, 6.0, probe.publisher(Twist, 'cmd_vel'), cmd)
    walking = [tilt_deg(m) for m in odom[n:]]
    end = odom[-1].pose.pose.position
    assert math.hypot(end.x - start.x, end.z - start.z) > 0.05        # it did walk
    print(f'walking 6 s: tilt max {max(walking):.3f} deg, walked '
          f'{math.hypot(end.x - start.x, end.z - start.z):.3f} m')
    assert max(walking) < 1.0, max(walking)
    assert values(find_status(diag, 'virtual_tigerbug: body'))['falls'] == '0'

    # leveling off: back to the slope
    set_leveling(probe, False)
    n = len(odom)
    assert probe.wait_for(lambda: tilt_deg(odom[-1]) > 9.5, 30), tilt_deg(odom[-1])
    # settled back on the slope as above: the last second all past 9.5 deg (the first crossing
    # may still be on the way: under load (CI) one sample of the way back read 9.48 deg)
    assert probe.wait_for(lambda: len(odom) > n + 50 and min(tilt_deg(m) for m in odom[-50:]) > 9.5, 30), \
        min(tilt_deg(m) for m in odom[-50:])
    n = len(odom)
    hold(probe, 1.0)
    assert min(tilt_deg(m) for m in odom[n:]) > 9.5
    print(f'leveling off: tilt {tilt_deg(odom[-1]):.3f} deg')
    assert 'FALL' not in vt.output


@pytest.mark.parametrize('chain', [(math.radians(17), 'kinematic')], indirect=True)   # exact reach
def test_steeper_slope_levels_as_far_as_the_legs_reach(chain):
    vt, probe = chain
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    states = probe.subscribe(GaitState, 'gait_state', qos=100)
    diag = probe.subscribe(DiagnosticArray, 'diagnostics')
    joints = probe.subscribe(JointState, 'joint_states', qos=100)
    assert probe.wait_for(lambda: states and states[-1].state == 'standing' and odom
                          and odom[-1].pose.pose.position.z > 0.09, 60)
    # wait until the posture controller reports the reach limit
    assert probe.wait_for(lambda: (s := find_status(diag, 'posture_controller: leveling')) is not None
                          and values(s)['limited_by_reach'] == 'True', 30)
    s = find_status(diag, 'posture_controller: leveling')
    assert s.level == b'\x01' and "limited by the legs' reach" in s.message, s.message
    hold(probe, 2.0)
    tilt = tilt_deg(odom[-1])
    print(f'\n17 deg slope: tilt {tilt:.2f} deg; {s.message}')
    assert 2.0 < tilt < 14.0, tilt                      # levelled part of the way, not all
    # never beyond a joint limit (what the driver commanded the servos)
    assert joints
    lo = {n: TIGERBUG.joint_limits[('hip', 'knee', 'ankle').index(n.split('_')[1])] for n in JOINT_NAMES}
    for m in joints:
        for name, q in zip(m.name, m.position):
            assert lo[name].lower - 1e-6 <= q <= lo[name].upper + 1e-6, (name, q)
    assert values(find_status(diag, 'virtual_tigerbug: body'))['falls'] == '0'
