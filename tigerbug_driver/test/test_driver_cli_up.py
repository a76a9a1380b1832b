"""`tigerbug up --sim`: the real graph, each node its own process, driven over real topics.

Brings up virtual_tigerbug, ssc32_driver (on the virtual robot's pseudo-terminal),
posture_controller and gait_controller with the installed `tigerbug` command, walks with cmd_vel
(odom must move), SIGKILLs the gait controller (it must be restarted and walk again), then SIGINTs
the command: every node must exit with status 0 within a few seconds, and the servos end as
configured (--on-exit relax: the virtual robot, stopped after the driver, sinks onto its belly).
"""
import math
import os
import re
import signal
import time

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from tigerbug_msgs.msg import GaitState

from tigerbug_testing import NodeProcess, ros_domain, ros_probe, tigerbug_exe  # noqa: F401

NODES = ('virtual_tigerbug', 'ssc32_driver', 'state_publisher', 'posture_controller', 'gait_controller')


def pids(up):
    """The pid of every node start the supervisor announced, in order."""
    return [(m.group(1), int(m.group(2))) for m in re.finditer(r'(?:started|restarted) (\w+) \(pid (\d+)\)', up.output)]


def alive(pid):
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False


def walk(probe, pub, odom, seconds, vx=0.06):
    """Publish cmd_vel for ``seconds``; returns the odom (x, y) before and after."""
    assert probe.wait_for(lambda: bool(odom), 30), 'no odom'
    p0 = odom[-1].pose.pose.position
    start = (p0.x, p0.y)
    cmd = Twist()
    cmd.linear.x = vx
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        pub.publish(cmd)
        probe.spin_for(0.05)
    pub.publish(Twist())
    p1 = odom[-1].pose.pose.position
    return start, (p1.x, p1.y)


def test_up_sim_walks_restarts_a_killed_node_and_stops_cleanly_on_sigint(ros_domain, ros_probe, tmp_path):
    up = NodeProcess([tigerbug_exe(), 'up', '--sim', '--gait', 'tripod', '--on-exit', 'relax'],
                     env=ros_domain.env(), name='up')
    try:
        for name in NODES:
            up.wait_for_output(rf'started {name} \(pid \d+\)', timeout=60)
        gait = ros_probe.subscribe(GaitState, 'gait_state')
        odom = ros_probe.subscribe(Odometry, 'ground_truth/odom')
        joints = ros_probe.subscribe(JointState, 'joint_states')
        pub = ros_probe.publisher(Twist, 'cmd_vel')
        assert ros_probe.wait_for(lambda: gait and gait[-1].state in ('standing', 'walking') and joints, 60), \
            up.output
        assert ros_probe.wait_for(lambda: pub.get_subscription_count() > 0, 20)

        (x0, y0), (x1, y1) = walk(ros_probe, pub, odom, 5.0)
        assert x1 - x0 > 0.05, f'odom moved only {x1 - x0:.4f} m in x'
        assert abs(y1 - y0) < 0.5 * (x1 - x0)
        assert gait[-1].gait == 'tripod'

        # a second gait controller on the same domain refuses to start, saying why
        rival = NodeProcess.ros_run('tigerbug_control', 'gait_controller', [], env=ros_domain.env())
        assert rival.proc.wait(30) == 2, rival.output
        assert 'refusing to start: another controller is running' in rival.output, rival.output
        assert 'Traceback' not in rival.output

        # SIGKILL the gait controller: the supervisor restarts it and the robot walks again,
        # starting from the last commanded pose (no jump to the resting pose, the body stays up)
        targets = ros_probe.subscribe(JointState, 'joint_targets')
        ros_probe.spin_for(1.0)                     # stand still (cmd_vel timed out)
        z_before = odom[-1].pose.pose.position.z
        n_odom = len(odom)
        first = dict(pids(up))['gait_controller']
        os.kill(first, signal.SIGKILL)
        ros_probe.spin_for(0.3)
        n_old = len(targets)
        last_old = dict(zip(targets[-1].name, targets[-1].position))
        up.wait_for_output(r'gait_controller exited \(killed by SIGKILL\).*restarting in', timeout=20)
        up.wait_for_output(r'restarted gait_controller \(pid \d+\)', timeout=30)
        second = pids(up)[-1][1]
        assert second != first and alive(second)
        gait.clear()
        # (its publishers match the probe one by one under load: wait for its joint_targets too)
        assert ros_probe.wait_for(lambda: gait and gait[-1].state in ('standing', 'walking')
                                  and len(targets) > n_old, 60), up.output
        new = targets[n_old:]
        cap = math.radians(545.5) / 50.0 + 1e-6        # rad per 50 Hz cycle
        # the new controller resumed from the driver's last commanded pose (not the resting pose);
        # its first cycle comes after this line (the log's time is the clock the stamps use)
        resumed = re.compile(r'\[(\d+\.\d+)\] \[gait_controller\]: started from the last commanded pose')
        up.wait_for_output(resumed.pattern, timeout=10)
        t_resumed = float([m for m in map(resumed.search, up.lines) if m][-1].group(1))

        def stamp(m):
            return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        prev, prev_t = last_old, t_resumed
        for msg in new:
            cur = dict(zip(msg.name, msg.position))
            # cycles since the resume or the message before (the probe may miss the new controller's
            # first messages, and some later ones, while discovery matches its publisher)
            cycles = max(1, math.ceil((stamp(msg) - prev_t) * 50.0 - 1e-6))
            step = max(abs(cur[k] - prev[k]) for k in cur)
            assert step <= cap * cycles, f'a jump of {step:.3f} rad in {cycles} cycle(s) after the restart'
            prev, prev_t = cur, stamp(msg)
        z_min = min(o.pose.pose.position.z for o in odom[n_odom:])
        assert z_min > z_before - 0.01, f'the body dropped {1000 * (z_before - z_min):.0f} mm at the restart'
        # walks again (how fast depends on the machine's load: up to 20 s for 3 cm at 6 cm/s)
        (x0, _), (x1, _) = walk(ros_probe, pub, odom, 4.0)
        t_end = time.monotonic() + 16.0
        while x1 - x0 <= 0.03 and time.monotonic() < t_end:
            _, (x1, _) = walk(ros_probe, pub, odom, 1.0)
        assert x1 - x0 > 0.03, f'after the restart odom moved only {x1 - x0:.4f} m'
        standing_z = odom[-1].pose.pose.position.z
    finally:
        # Ctrl-C; watch the virtual robot while the graph stops (it is stopped after the driver).
        t0 = time.monotonic()
        up.send_signal(signal.SIGINT)
        while up.proc.poll() is None and time.monotonic() - t0 < 30:
            ros_probe.spin_once(0.05)
        took = time.monotonic() - t0
        code = up.stop(signal.SIGINT, timeout=10)
    assert code == 0, up.output
    # --on-exit relax: the driver powered the servos down and the virtual robot, still running,
    # saw it: the body sank onto its belly.
    assert odom[-1].pose.pose.position.z < standing_z - 0.03, (standing_z, odom[-1].pose.pose.position.z)
    assert took < 15.0, f'the graph took {took:.1f} s to stop'
    for name in NODES:
        assert re.search(rf'{name} stopped: exit status 0, [\d.]+ s after SIGINT', up.output), up.output
    assert 'all 5 running nodes stopped cleanly' in up.output
    assert not [pid for _, pid in pids(up) if alive(pid)]
    # every node's own output was shown with its name in front
    for name in NODES:
        assert re.search(rf'^\[{name}\]\s+\S', up.output, re.M), name


def test_up_exits_non_zero_when_a_node_cannot_start(ros_domain, tmp_path):
    """A node that exits at start-up (the driver refuses an unusable calibration): the command
    gives up with 1. A parameter file that is not one is refused before anything starts."""
    up = NodeProcess([tigerbug_exe(), 'up', '--sim', '-p', 'ssc32_driver:calibration:=/nonexistent.yaml',
                      '--max-restarts', '1'], env=ros_domain.env(), name='up')
    assert up.proc.wait(90) == 1, up.output
    up.stop()
    assert 'could not start the graph' in up.output or 'could not start; giving up' in up.output
    assert not [pid for _, pid in pids(up) if alive(pid)]
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gait_controller: [this is not, a parameter file\n')
    up = NodeProcess([tigerbug_exe(), 'up', '--sim', '--params', str(bad)], env=ros_domain.env(), name='up')
    assert up.proc.wait(30) == 1, up.output
    up.stop()
    assert f'tigerbug up: parameter file {bad}' in up.output and 'started' not in up.output


def test_nodes_die_with_a_killed_supervisor_and_an_early_ctrl_c_is_clean(ros_domain, tmp_path):
    # SIGKILL of `tigerbug up`: every node notices (PR_SET_PDEATHSIG, and its parent-pid watch)
    up = NodeProcess([tigerbug_exe(), 'up', '--sim'], env=ros_domain.env(), name='up')
    for name in NODES:
        up.wait_for_output(rf'started {name} \(pid \d+\)', timeout=60)
    nodes = [pid for _, pid in pids(up)]
    time.sleep(1.0)
    up.proc.kill()
    up.proc.wait(10)
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and any(alive(p) for p in nodes):
        time.sleep(0.2)
    assert not [p for p in nodes if alive(p)], 'nodes outlived their supervisor'
    # Ctrl-C within the first second: a clean stop, exit 0, no traceback
    for delay in (1.0, 2.5):        # after the interpreter started (before: see docs), nodes starting
        up = NodeProcess([tigerbug_exe(), 'up', '--sim'], env=ros_domain.env(), name='up')
        time.sleep(delay)
        code = up.stop(signal.SIGINT, timeout=30)
        assert code == 0, up.output
        assert 'Traceback' not in up.output and 'KeyboardInterrupt' not in up.output, up.output
        assert not [p for _, p in pids(up) if alive(p)]
