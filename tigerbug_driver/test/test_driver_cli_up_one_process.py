"""`tigerbug up --sim --one-process`: ssc32_driver, posture_controller and gait_controller as the
nodes of one process (tigerbug_control robot_side), driven over real topics.

With a parameter file, a namespace and a remapping (each node must get them as its own process
would): the three nodes appear under the namespace, the gait is the file's, the robot walks on the
remapped cmd_vel; each node runs on a thread named after it; SIGINT stops the graph with exit
status 0, the driver last (--on-exit relax: the virtual robot sinks onto its belly). A node that
cannot start (an unusable calibration) ends the process with its own refusal, and the graph gives
up with 1.
"""
import re
import signal
import time

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from tigerbug_msgs.msg import GaitState

from tigerbug_testing import NodeProcess, ros_domain, ros_probe, tigerbug_exe  # noqa: F401

ROBOT_SIDE = ('ssc32_driver', 'posture_controller', 'gait_controller')


def thread_names(pid):
    """The names (/proc comm) of a process's threads."""
    from pathlib import Path
    names = []
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            names.append((task / 'comm').read_text().strip())
        except OSError:
            pass
    return names


def test_up_one_process_takes_params_namespace_remaps_walks_and_stops_cleanly(ros_domain, ros_probe, tmp_path):
    params = tmp_path / 'params.yaml'
    params.write_text('gait_controller:\n  ros__parameters:\n    gait: ripple\n'
                      'posture_controller:\n  ros__parameters:\n    gain: 1.5\n')
    up = NodeProcess([tigerbug_exe(), 'up', '--sim', '--one-process', '--physics', 'kinematic',
                      '--on-exit', 'relax', '--params', str(params), '--namespace', 'bug1',
                      '-r', 'cmd_vel:=/nav/cmd_vel'], env=ros_domain.env(), name='up')
    try:
        match = up.wait_for_output(r'started robot_side \(pid (\d+)\)', timeout=60)
        pid = int(match.group(1))
        for name in ('virtual_tigerbug', 'state_publisher'):
            up.wait_for_output(rf'started {name} \(pid \d+\)', timeout=60)
        assert not re.search(r'started (ssc32_driver|posture_controller|gait_controller) ', up.output)
        gait = ros_probe.subscribe(GaitState, '/bug1/gait_state')
        odom = ros_probe.subscribe(Odometry, '/bug1/ground_truth/odom')
        pub = ros_probe.publisher(Twist, '/nav/cmd_vel')
        assert ros_probe.wait_for(lambda: gait and gait[-1].state in ('standing', 'walking'), 60), up.output
        names = ros_probe.node.get_node_names_and_namespaces()
        for node in ROBOT_SIDE:
            assert (node, '/bug1') in names, names
        assert gait[-1].gait == 'ripple', 'the parameter file did not reach gait_controller'
        assert gait[-1].header.frame_id == 'bug1/base_link', 'no frame_prefix under the namespace'
        assert set(thread_names(pid)) >= {'ssc32_driver', 'posture_control', 'gait_controller'}, thread_names(pid)
        assert ros_probe.wait_for(lambda: pub.get_subscription_count() > 0, 20)
        assert ros_probe.wait_for(lambda: bool(odom), 30), 'no odom'
        x0 = odom[-1].pose.pose.position.x
        cmd = Twist()
        cmd.linear.x = 0.06
        deadline = time.monotonic() + 20.0
        while odom[-1].pose.pose.position.x - x0 <= 0.03 and time.monotonic() < deadline:
            pub.publish(cmd)
            ros_probe.spin_for(0.05)
        pub.publish(Twist())
        assert odom[-1].pose.pose.position.x - x0 > 0.03, 'the remapped cmd_vel did not walk the robot'
        assert gait[-1].state == 'walking' or any(g.state == 'walking' for g in gait[-50:])
        ros_probe.spin_for(1.0)
        standing_z = odom[-1].pose.pose.position.z
    finally:
        t0 = time.monotonic()
        up.send_signal(signal.SIGINT)
        while up.proc.poll() is None and time.monotonic() - t0 < 30:
            ros_probe.spin_once(0.05)
        took = time.monotonic() - t0
        code = up.stop(signal.SIGINT, timeout=10)
    assert code == 0, up.output
    assert took < 15.0, f'the graph took {took:.1f} s to stop'
    assert 'ssc32_driver: stopped (on_exit=relax)' in up.output, up.output
    assert odom[-1].pose.pose.position.z < standing_z - 0.03, (standing_z, odom[-1].pose.pose.position.z)
    assert re.search(r'robot_side stopped: exit status 0, [\d.]+ s after SIGINT', up.output), up.output
    assert 'all 3 running nodes stopped cleanly' in up.output, up.output
    assert 'Traceback' not in up.output, up.output


def test_up_one_process_gives_up_when_a_node_cannot_start(ros_domain, tmp_path):
    up = NodeProcess([tigerbug_exe(), 'up', '--sim', '--one-process', '--physics', 'kinematic',
                      '-p', 'ssc32_driver:calibration:=/nonexistent.yaml', '--max-restarts', '1'],
                     env=ros_domain.env(), name='up')
    assert up.proc.wait(90) == 1, up.output
    up.stop()
    assert re.search(r'ssc32_driver: calibration refused: .*nonexistent', up.output), up.output
    assert 'robot_side exited (exit status 1)' in up.output, up.output
    assert 'could not start the graph' in up.output or 'could not start; giving up' in up.output
    assert 'Traceback' not in up.output, up.output
