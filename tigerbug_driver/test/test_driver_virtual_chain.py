"""The whole chain over DDS and a real pseudo-terminal: gait_controller -> ssc32_driver -> pty ->
virtual_tigerbug. Walking forward, turning, and an arc, seen in the virtual robot's ground truth
(`ground_truth/odom`); the gait controller's leg odometry (`odom`) follows it.

Tolerance: the gait controller moves the stance feet by the applied velocity / rate_hz each
cycle, and GaitState reports that applied velocity every cycle, so the distance the legs commanded
is known exactly: the odometry must match it within 5 % + 5 mm (1 us servo steps put each foot
within ~1 mm; a swing that lands while the body moves and the start/stop ramps cost a little). The
wall-clock figure (0.02 m/s x 10 s = 0.2 m) is only held to 25 %: under CPU load (other suites
running) the 50 Hz timer runs late and fewer cycles happen in 10 s.
"""
import math
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from tigerbug_msgs.msg import GaitState

from tigerbug.body import rpy_from_quaternion
from tigerbug_testing import NodeProcess, body_values

RATE = 50.0


def yaw_of(msg: Odometry) -> float:
    o = msg.pose.pose.orientation
    return rpy_from_quaternion(o.x, o.y, o.z, o.w)[2]


@pytest.fixture
def chain(ros_domain, ros_probe, tmp_path):
    link = str(tmp_path / 'ssc32')
    env = ros_domain.env()
    procs = []
    try:
        vt = NodeProcess.ros_run('tigerbug_driver', 'virtual_tigerbug', [
            '--ros-args', '-p', f'port_link:={link}', '-p', 'physics:=kinematic',
            '-p', 'diagnostics_period:=0.25'], env=env)
        procs.append(vt)
        vt.wait_for_output('virtual TigerBug: SSC-32 emulator', 60)
        procs.append(NodeProcess.ros_run('tigerbug_driver', 'ssc32_driver',
                                         ['--ros-args', '-p', f'port:={link}'], env=env))
        procs.append(NodeProcess.ros_run('tigerbug_control', 'gait_controller',
                                         ['--ros-args', '-p', f'rate_hz:={RATE}'], env=env))
        yield vt, ros_probe
    finally:
        codes = [p.stop() for p in reversed(procs)]
    assert all(c == 0 for c in codes), '\n'.join(p.output[-2000:] for p in procs)


def wait_standing(probe, odom, states, timeout=60.0):
    assert probe.wait_for(lambda: states and states[-1].state == 'standing'
                          and odom and odom[-1].pose.pose.position.z > 0.1, timeout), \
        f'never stood up: state {states[-1].state if states else None}, ' \
        f'z {odom[-1].pose.pose.position.z if odom else None}'
    probe.spin_for(0.5)


def drive(probe, pub, states, vx, wz, seconds):
    """Publish cmd_vel for ``seconds``, then zero until the walk stops; returns what the gait
    controller applied, integrated over its cycles: (distance along the path, heading change)."""
    cmd = Twist()
    cmd.linear.x, cmd.angular.z = vx, wz
    first = len(states)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        pub.publish(cmd)
        probe.spin_for(0.05)
    pub.publish(Twist())
    assert probe.wait_for(lambda: states[-1].state == 'standing' and states[-1].vx == 0.0
                          and states[-1].wz == 0.0, 20)
    probe.spin_for(0.5)
    run = states[first - 1 if first else 0:]
    dist = yaw = 0.0
    for a, b in zip(run, run[1:]):
        n = b.cycle - a.cycle if b.cycle >= a.cycle else 1
        dist += b.vx * n / RATE
        yaw += b.wz * n / RATE
    return dist, yaw


def test_walk_turn_and_arc(chain):
    vt, probe = chain
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    legs = probe.subscribe(Odometry, 'odom')
    states = probe.subscribe(GaitState, 'gait_state', qos=100)
    diag = probe.subscribe(DiagnosticArray, 'diagnostics')
    pub = probe.publisher(Twist, 'cmd_vel')
    wait_standing(probe, odom, states)
    assert legs, 'gait_controller publishes no leg odometry'
    start_truth, start_legs = odom[-1].pose.pose, legs[-1].pose.pose
    assert legs[-1].header.frame_id == 'odom' and legs[-1].child_frame_id == 'base_link'
    assert legs[-1].pose.covariance[0] == 0.0           # standing up moved it nowhere

    # forward: 0.02 m/s for 10 s
    p0, y0 = odom[-1].pose.pose.position, yaw_of(odom[-1])
    commanded, _ = drive(probe, pub, states, 0.02, 0.0, 10.0)
    p1, y1 = odom[-1].pose.pose.position, yaw_of(odom[-1])
    dx, dy = p1.x - p0.x, p1.y - p0.y
    print(f'\nforward: odom dx {dx:.4f} m, dy {dy:.4f} m, dyaw {y1 - y0:.4f} rad; the gait controller '
          f'applied {commanded:.4f} m (0.2 m by the wall clock)')
    assert dx == pytest.approx(commanded, rel=0.05, abs=0.005), (dx, commanded)
    assert dx == pytest.approx(0.2, rel=0.25)
    assert abs(dy) < 0.01 and abs(y1 - y0) < 0.03
    assert abs(p1.z - p0.z) < 0.003

    # turn on the spot: 0.2 rad/s for 4 s
    p0, y0 = p1, y1
    _, commanded_yaw = drive(probe, pub, states, 0.0, 0.2, 4.0)
    p1, y1 = odom[-1].pose.pose.position, yaw_of(odom[-1])
    turned = math.remainder(y1 - y0, 2 * math.pi)
    print(f'turn: odom {turned:.4f} rad, applied {commanded_yaw:.4f} rad (0.8 by the wall clock), '
          f'drift {math.hypot(p1.x - p0.x, p1.y - p0.y) * 1000:.1f} mm')
    assert turned == pytest.approx(commanded_yaw, rel=0.05, abs=0.02), (turned, commanded_yaw)
    assert turned > 0.4
    assert math.hypot(p1.x - p0.x, p1.y - p0.y) < 0.01

    # arc: 0.02 m/s with 0.15 rad/s for 6 s: radius 0.13 m, curving left
    p0, y0 = p1, y1
    dist, dyaw = drive(probe, pub, states, 0.02, 0.15, 6.0)
    p1, y1 = odom[-1].pose.pose.position, yaw_of(odom[-1])
    turned = math.remainder(y1 - y0, 2 * math.pi)
    assert turned == pytest.approx(dyaw, rel=0.05, abs=0.02)
    # the chord of that arc, in the start heading's frame
    c, s = math.cos(y0), math.sin(y0)
    fx, fy = c * (p1.x - p0.x) + s * (p1.y - p0.y), -s * (p1.x - p0.x) + c * (p1.y - p0.y)
    radius = dist / dyaw
    print(f'arc: odom turned {turned:.4f} rad (applied {dyaw:.4f}), chord ({fx:.4f}, {fy:.4f}) m, '
          f'ideal arc ({radius * math.sin(dyaw):.4f}, {radius * (1 - math.cos(dyaw)):.4f}) m')
    assert fx == pytest.approx(radius * math.sin(dyaw), rel=0.1, abs=0.005)
    assert fy == pytest.approx(radius * (1 - math.cos(dyaw)), rel=0.15, abs=0.005)
    assert fy > 0.01                                  # an arc, not a straight line

    # the leg odometry (both started at the origin, heading 0) after 0.35 m and 1.7 rad of walking
    tp, lp = odom[-1].pose.pose.position, legs[-1].pose.pose.position
    err = math.hypot(tp.x - lp.x, tp.y - lp.y)
    sigma = math.sqrt(legs[-1].pose.covariance[0] + legs[-1].pose.covariance[7])
    print(f'leg odometry: {err * 1000:.1f} mm off the ground truth, 1 sigma {sigma * 1000:.1f} mm, '
          f'heading {math.degrees(yaw_of(legs[-1]) - yaw_of(odom[-1])):.2f} deg')
    assert (start_truth.position.x, start_legs.position.x) == pytest.approx((0.0, 0.0), abs=2e-3)
    assert err < 0.02 and err < 2 * sigma, (err, sigma)
    assert abs(math.remainder(yaw_of(legs[-1]) - yaw_of(odom[-1]), 2 * math.pi)) < 0.05
    assert lp.z == pytest.approx(tp.z, abs=0.005)

    # no falls, anywhere
    diag.clear()
    assert probe.wait_for(lambda: body_values(diag) is not None, 10)
    assert body_values(diag)['falls'] == '0'
    assert 'FALL' not in vt.output


def test_relax_rests_the_controller_and_enable_raises_the_robot(chain):
    """Issue 18, point 1, end to end: ssc32_driver/relax sits the robot down and powers the servos
    off; the gait controller sees `servo_power` relaxed and goes to resting (it does not re-power
    them, however long it runs); ssc32_driver/enable powers them again and the controller rises and
    stands on its own."""
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String
    from std_srvs.srv import Trigger
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    vt, probe = chain
    odom = probe.subscribe(Odometry, 'ground_truth/odom')
    states = probe.subscribe(GaitState, 'gait_state', qos=100)
    power = probe.subscribe(String, 'servo_power', qos=latched)
    wait_standing(probe, odom, states)
    assert probe.wait_for(lambda: power and power[-1].data == 'powered', 10), power

    res = probe.call(Trigger, 'ssc32_driver/relax', Trigger.Request(), timeout=20)
    assert res is not None and res.success, res
    assert probe.wait_for(lambda: power[-1].data == 'relaxed', 10), [m.data for m in power]
    assert probe.wait_for(lambda: states[-1].state == 'resting', 10), states[-1].state
    vt.wait_for_output('powered down: every servo relaxed', 10)
    # relaxed stays relaxed: 2 s of controller cycles later, still resting, the body still down
    probe.spin_for(2.0)
    assert states[-1].state == 'resting' and power[-1].data == 'relaxed'
    assert odom[-1].pose.pose.position.z < 0.08, odom[-1].pose.pose.position.z

    res = probe.call(Trigger, 'ssc32_driver/enable', Trigger.Request(), timeout=20)
    assert res is not None and res.success, res
    assert probe.wait_for(lambda: power[-1].data == 'powered', 10)
    wait_standing(probe, odom, states, timeout=30)
    seen = [s.state for s in states]
    assert 'rising' in seen[seen.index('resting'):], 'the controller stood up without rising'
