"""The real chain on rough ground (issue 12, over DDS): `tigerbug up --sim --terrain FILE --gait
free` -- virtual_tigerbug on MuJoCo with a rubble height field, ssc32_driver on its pseudo-terminal,
posture_controller levelling, gait_controller walking the free gait -- walks 1 m forward (the
virtual robot's ground truth) with no fall, and every joint command the gait controller sent is
inside the Table 1 limits.

The rubble is mild (4 mm RMS, 80 mm features: bench/mild_rubble.yaml with a fixed seed), and the
gait controller walks blind (use_foot_contacts:=false): its feet land at the height it expects
either way, and on the terrain course the free gait falls on 10 mm RMS rubble in every seed, with
contact or without (README, "Measured figures"). With the foot contacts this chain walked the metre
in about 30 s on a lightly loaded machine but crawled under load (0.2-0.7 m in 150 s at load
average 6-20: the lift rule waiting on late contacts), so the test does not depend on them.
0.1 m/s (within max_linear_speed) keeps the walk to about 12 s.
"""
import re
import signal
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from tigerbug_msgs.msg import GaitState

from tigerbug.model import JOINT_NAMES, TIGERBUG
from tigerbug_testing import NodeProcess, body_values, ros_domain, ros_probe, tigerbug_exe  # noqa: F401

NODES = ('virtual_tigerbug', 'ssc32_driver', 'state_publisher', 'posture_controller', 'gait_controller')
SPEED = 0.1         # m/s
DISTANCE = 1.0      # m


def test_free_gait_walks_a_metre_of_rubble_over_dds_without_a_fall(ros_domain, ros_probe, tmp_path):
    terrain = tmp_path / 'rubble.yaml'
    terrain.write_text('kind: rubble\nrms: 0.004\nfeature: 0.08\nseed: 2\n')
    up = NodeProcess([tigerbug_exe(), 'up', '--sim', '--terrain', str(terrain), '--gait', 'free',
                      '-p', 'gait_controller:use_foot_contacts:=false',
                      '-p', 'virtual_tigerbug:diagnostics_period:=0.25'], env=ros_domain.env(), name='up')
    try:
        for name in NODES:
            up.wait_for_output(rf'started {name} \(pid \d+\)', timeout=60)
        up.wait_for_output(r'physics mujoco', timeout=60)
        assert 'rubble' in up.output, up.output
        gait = ros_probe.subscribe(GaitState, 'gait_state')
        odom = ros_probe.subscribe(Odometry, 'ground_truth/odom')
        targets = ros_probe.subscribe(JointState, 'joint_targets')
        pose = ros_probe.subscribe(PoseStamped, 'body_pose')
        diag = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
        pub = ros_probe.publisher(Twist, 'cmd_vel')
        assert ros_probe.wait_for(lambda: gait and gait[-1].state == 'standing' and odom
                                  and odom[-1].pose.pose.position.z > 0.09, 90), up.output
        assert ros_probe.wait_for(lambda: pub.get_subscription_count() > 0 and body_values(diag), 20)
        assert gait[-1].gait == 'free'
        ros_probe.spin_for(1.0)
        falls0 = int(body_values(diag)['falls'])
        p0 = odom[-1].pose.pose.position
        cmd = Twist()
        cmd.linear.x = SPEED
        # About 12 s on a quiet machine; under load (other suites) the 50 Hz cycles and the
        # simulation run late and the walk is slower in wall time: it may go on up to 150 s while
        # it keeps moving (5 cm in every 10 s)
        t0 = time.monotonic()
        x = 0.0
        progress = [(t0, 0.0)]
        while x < DISTANCE:
            now = time.monotonic()
            stuck = now - progress[0][0] > 10.0 and x - progress[0][1] < 0.05
            assert now - t0 < 150.0 and not stuck, f'walked only {x:.3f} m in {now - t0:.0f} s'
            pub.publish(cmd)
            ros_probe.spin_for(0.05)
            x = odom[-1].pose.pose.position.x - p0.x
            progress.append((time.monotonic(), x))
            while progress[0][0] < progress[-1][0] - 10.0:
                progress.pop(0)
        pub.publish(Twist())
        ros_probe.spin_for(0.5)
        y = odom[-1].pose.pose.position.y - p0.y
        assert abs(y) < 0.3 * x, f'{y:.3f} m sideways'
        assert 'walking' in {g.state for g in gait} and {g.gait for g in gait} == {'free'}
        diag.clear()
        assert ros_probe.wait_for(lambda: body_values(diag) is not None, 10)
        assert int(body_values(diag)['falls']) == falls0, body_values(diag)
        assert not re.search(r'\[virtual_tigerbug\].*FALL #', up.output), up.output[-3000:]
        # the body stayed up on its legs all the way
        assert min(o.pose.pose.position.z for o in odom[-50:]) > 0.08
        # posture_controller is in the chain (its body_pose reaches the gait controller)
        assert pose, 'no body_pose from posture_controller'
        # every joint command inside Table 1
        assert len(targets) > 200
        for m in targets:
            assert list(m.name) == list(JOINT_NAMES)
            q = np.array(m.position).reshape(6, 3)
            assert np.all(np.isfinite(q)) and TIGERBUG.within_limits(q).all(), q
    finally:
        code = up.stop(signal.SIGINT, timeout=20)
    assert code == 0, up.output[-3000:]
