"""Two hosts, one robot: the graph across a real network (Linux network namespaces).

Three hosts on a bridged subnet (tigerbug_testing.netns): `robot` runs three robot graphs with
`tigerbug up --sim --physics kinematic` (the light body: three MuJoCo bodies would load the
machine for nothing the network tests look at), each in its own ROS namespace --

- ``bug1`` with the ROS environment's discovery (SUBNET: multicast over the bridge),
- ``bug2`` with ``--peers <operator>`` (no multicast; discovery only with that host),
- ``bug3`` with ``--localhost``;

`operator` drives them (a probe node in a process on that host, and `tigerbug record` run
there); `other` is a third host nobody named. A probe on the robot host watches the robots from
where they run (to see what happens while the link is down).

One set of graphs for the whole module (they take most of the time to start); walks are short.
Skipped, with the reason, where network namespaces cannot be made (not root / no CAP_NET_ADMIN).
No traffic control here (the kernel has no netem): loss and delay are not modelled, only a link
that goes down and comes back.
"""
from __future__ import annotations

import math
import re
import shutil
import time

import pytest
from geometry_msgs.msg import Pose, Twist
from rosbags.highlevel import AnyReader
from tigerbug_msgs.srv import SetGait

from tigerbug.body import quaternion_from_rpy, rpy_from_quaternion
from tigerbug_testing import DomainLease, netns

# one worker runs the whole module (pytest-xdist --dist loadgroup): one network, one set of graphs
# its three robot graphs run between its tests, and load the machine like two tests
pytestmark = [pytest.mark.xdist_group('network'), pytest.mark.hold_slot(2)]

CMD_VEL_TIMEOUT = 0.5       # gait_controller's default (s)
ROBOTS = ('bug1', 'bug2', 'bug3')


GAIT_STATE, ODOM, TWIST = 'tigerbug_msgs/msg/GaitState', 'nav_msgs/msg/Odometry', 'geometry_msgs/msg/Twist'


def wait(predicate, timeout: float = 30.0, interval: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(interval)
    return True


def twist(vx=0.0, vy=0.0, wz=0.0) -> Twist:
    m = Twist()
    m.linear.x, m.linear.y, m.angular.z = vx, vy, wz
    return m


def state(probe, ns: str) -> str | None:
    last = probe.last(f'/{ns}/gait_state')
    return last[1].state if last else None


def xy(probe, ns: str) -> tuple[float, float]:
    p = probe.last(f'/{ns}/odom')[1].pose.pose.position
    return p.x, p.y


def stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


@pytest.fixture(scope='module')
def net():
    reason = netns.unavailable_reason()
    if reason:
        pytest.skip(f'no network namespaces: {reason}')
    lease = DomainLease.acquire()
    network = netns.Network(('robot', 'operator', 'other'), domain_id=lease.id)
    try:
        network.start()
        yield network
    finally:
        network.close()
        lease.release()


@pytest.fixture(scope='module')
def robots(net):
    """The three robot graphs on the robot host, standing; the operator's and the robot host's
    probes, and two more: on the operator host one that names the robot host in its
    ROS_STATIC_PEERS, on `other` one with the default discovery."""
    exe = shutil.which('tigerbug')
    assert exe, 'the tigerbug command is not on PATH (source install/setup.bash)'
    robot, operator, other = net.hosts['robot'], net.hosts['operator'], net.hosts['other']
    flags = {'bug1': [], 'bug2': ['--peers', operator.address], 'bug3': ['--localhost']}
    ups = {ns: robot.start([exe, 'up', '--sim', '--physics', 'kinematic', '--gait', 'tripod',
                            '--namespace', ns, *flags[ns]],
                           env=robot.env(), name=ns) for ns in ROBOTS}
    probes = {'op': operator.probe('operator'), 'local': robot.probe('robot_local'),
              'peering': operator.probe('peering', env=operator.env(peers=[robot.address])),
              'stranger': other.probe('stranger')}
    for ns in ROBOTS:
        probes['op'].subscribe(GAIT_STATE, f'/{ns}/gait_state')
        # bug1's on the robot host: every message, none dropped
        probes['local'].subscribe(GAIT_STATE, f'/{ns}/gait_state', depth=2000 if ns == 'bug1' else 10)
    for ns in ('bug1', 'bug2'):
        probes['op'].subscribe(ODOM, f'/{ns}/odom')
    probes['local'].subscribe(ODOM, '/bug1/odom', depth=2000)
    # every command that reaches the robot host, received as the gait controller receives them
    probes['local'].subscribe(TWIST, '/bug1/cmd_vel', depth=2000, best_effort=True)
    standing = ('standing', 'walking')
    local = probes['local']
    ok = wait(lambda: all(state(local, ns) in standing for ns in ROBOTS), timeout=90)
    if not ok:
        pytest.fail(f'not all robots stand: {({ns: state(local, ns) for ns in ROBOTS})}\n'
                    + '\n'.join(f'--- {ns}\n{up.output}' for ns, up in ups.items()), pytrace=False)
    assert wait(lambda: all(state(probes['op'], ns) in standing for ns in ('bug1', 'bug2')), timeout=30), \
        'the operator host does not see bug1/bug2'
    yield {'ups': ups, **probes}
    for up in ups.values():
        up.stop(timeout=20)


def test_up_prints_the_discovery_range_it_uses(robots):
    ups = robots['ups']
    line = r'\[tigerbug\]\s+discovery: ROS_DOMAIN_ID=\d+, range '
    assert re.search(line + r'SUBNET \(ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET\).*any host on this subnet',
                     ups['bug1'].output), ups['bug1'].output
    assert re.search(line + r'LOCALHOST .*static peers: 10\.\d+\.\d+\.2 -- this host, the static peers',
                     ups['bug2'].output), ups['bug2'].output
    assert re.search(line + r'LOCALHOST \(.*Fast DDS bound to 127\.0\.0\.1\).*only this host can see and command',
                     ups['bug3'].output), ups['bug3'].output


def test_two_robots_on_one_host_driven_independently_from_the_operator_host(robots):
    """bug1 (multicast) walks forward, bug2 (--peers naming the operator) sideways, at once."""
    op, local = robots['op'], robots['local']
    (x1, y1), (x2, y2) = xy(op, 'bug1'), xy(op, 'bug2')
    op.repeat('/bug1/cmd_vel', twist(vx=0.08))
    op.repeat('/bug2/cmd_vel', twist(vy=0.08))
    # 5 cm each (how long that takes depends on the machine's load)
    try:
        walked = wait(lambda: xy(op, 'bug1')[0] - x1 > 0.05 and xy(op, 'bug2')[1] - y2 > 0.05, timeout=30)
    finally:
        op.repeat('/bug1/cmd_vel', None)
        op.repeat('/bug2/cmd_vel', None)
    (u1, v1), (u2, v2) = xy(op, 'bug1'), xy(op, 'bug2')
    assert walked, f'bug1 moved {u1 - x1:.3f} m forward, bug2 {v2 - y2:.3f} m sideways'
    assert abs(v1 - y1) < 0.4 * (u1 - x1)
    assert abs(u2 - x2) < 0.4 * (v2 - y2)
    # what the operator saw is what the robot host saw (odom follows the robot): the same message
    t_op, seen = op.last('/bug1/odom')
    there = local.wait_message('/bug1/odom', lambda m: stamp(m) == stamp(seen), since=0)
    assert there and there[1].pose.pose.position == seen.pose.pose.position
    # bug3 (--localhost) was not commanded and stayed where it stood
    assert state(local, 'bug3') == 'standing'


def test_set_gait_and_posture_over_the_link(robots):
    op = robots['op']
    res = op.call('tigerbug_msgs/srv/SetGait', '/bug1/gait_controller/set_gait', SetGait.Request(gait='ripple'),
                  timeout=20)
    assert res.success, res.message
    assert wait(lambda: op.last('/bug1/gait_state')[1].gait == 'ripple', timeout=10)
    bad = op.call('tigerbug_msgs/srv/SetGait', '/bug1/gait_controller/set_gait', SetGait.Request(gait='gallop'),
                  timeout=20)
    assert not bad.success and 'unknown gait' in bad.message
    # the operator's body offset comes back as the posture the gait controller walks with
    op.subscribe('geometry_msgs/msg/PoseStamped', '/bug1/body_pose')
    cmd = Pose()
    cmd.position.z = 0.01
    (cmd.orientation.x, cmd.orientation.y, cmd.orientation.z, cmd.orientation.w) = quaternion_from_rpy(0, 0, 0.1)
    op.repeat('/bug1/body_pose_cmd', cmd, 10)

    def posture():
        last = op.last('/bug1/body_pose')
        if last is None:
            return None
        p = last[1].pose
        return p.position.z, rpy_from_quaternion(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)[2]
    assert wait(lambda: posture() and abs(posture()[0] - 0.01) < 1e-3 and abs(posture()[1] - 0.1) < 0.01,
                timeout=15), posture()
    home = Pose()
    home.orientation.w = 1.0
    op.repeat('/bug1/body_pose_cmd', home, 10)
    assert wait(lambda: abs(posture()[0]) < 1e-3 and abs(posture()[1]) < 0.01, timeout=15), posture()
    op.repeat('/bug1/body_pose_cmd', None)
    res = op.call('tigerbug_msgs/srv/SetGait', '/bug1/gait_controller/set_gait', SetGait.Request(gait='tripod'),
                  timeout=20)
    assert res.success, res.message


def test_record_on_the_operator_host_reads_back_complete(robots, net, tmp_path):
    """`tigerbug record` on the operator host, while the operator drives bug1: every topic of the
    graph is in the bag, and every gait_state the robot host saw in the bag's span is in it."""
    op, local = robots['op'], robots['local']
    bag = tmp_path / 'over_the_link'
    operator = net.hosts['operator']
    n_local = local.count('/bug1/gait_state')
    rec = operator.start([shutil.which('tigerbug'), 'record', str(bag), '--namespace', 'bug1', '--duration', '3'],
                         env=operator.env(), name='record')
    op.repeat('/bug1/cmd_vel', twist(vx=0.05, wz=0.1))
    try:
        assert rec.proc.wait(60) == 0, rec.output
    finally:
        op.repeat('/bug1/cmd_vel', None)
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        read: dict[str, list] = {}
        for conn, _, raw in reader.messages():
            read.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    for topic in ('gait_state', 'joint_targets', 'joint_states', 'odom', 'imu', 'body_pose', 'cmd_vel', 'diagnostics'):
        assert counts.get(f'/bug1/{topic}', 0) > 0, (topic, counts)
    assert {t: len(m) for t, m in read.items()} == {t: n for t, n in counts.items() if n}
    stamps = [stamp(m) for m in read['/bug1/gait_state']]
    assert len(stamps) > 10, len(stamps)
    assert local.wait_message('/bug1/gait_state', lambda m: stamp(m) >= stamps[-1], since=n_local)
    seen = [stamp(m) for _, m in local.take('/bug1/gait_state', n_local)]
    span = [s for s in seen if stamps[0] <= s <= stamps[-1]]
    assert len(span) > 10, len(span)
    missing = sorted(set(span) - set(stamps))
    assert not missing, f'{len(missing)} of {len(span)} gait_state messages the robot published are not in the bag'


def test_localhost_robot_is_invisible_and_deaf_elsewhere_and_peers_limit_discovery(robots, net):
    """bug3 (--localhost): no host but its own sees or commands it, not even one that names the
    robot host in ROS_STATIC_PEERS. bug2 (--peers operator): the operator drives it (test above),
    `other`, not named, does not see it. bug1 (the SUBNET default) reaches everyone: the control."""
    op, local, peering, stranger = robots['op'], robots['local'], robots['peering'], robots['stranger']
    for probe in (peering, stranger):
        for ns in ROBOTS:
            probe.subscribe(GAIT_STATE, f'/{ns}/gait_state')
    # the controls: bug1 reaches everyone; bug2 also the host that names the robot host
    # (discovery settings are not access control)
    assert wait(lambda: peering.count('/bug1/gait_state') and stranger.count('/bug1/gait_state')
                and peering.count('/bug2/gait_state'), timeout=20)
    g0 = local.count('/bug3/gait_state')
    op.repeat('/bug3/cmd_vel', twist(vx=0.1))
    peering.repeat('/bug3/cmd_vel', twist(vx=0.1))
    time.sleep(2.0)
    for name, probe in (('operator', op), ('peering', peering), ('stranger', stranger)):
        assert probe.count_publishers('/bug3/gait_state') == 0, name
        assert probe.count_publishers('/bug3/odom') == 0, name
        assert probe.count_publishers('/bug3/joint_targets') == 0, name
        own = {'/bug3/cmd_vel', '/bug3/gait_state'}      # this probe's own endpoints
        assert not [t for t in probe.topic_names() if t.startswith('/bug3/') and t not in own], name
        assert probe.count('/bug3/gait_state') == 0, name
    # nothing subscribes to their commands, and bug3 did not move a leg for them
    assert op.subscription_count('/bug3/cmd_vel') == 0 and peering.subscription_count('/bug3/cmd_vel') == 0
    seen = [m for _, m in local.take('/bug3/gait_state', g0)]
    assert len(seen) > 50 and all(m.state == 'standing' and m.vx == 0.0 for m in seen), \
        'a command from another host reached the --localhost robot'
    op.repeat('/bug3/cmd_vel', None)
    peering.repeat('/bug3/cmd_vel', None)
    # ...while on its own host it is seen and driven
    local.repeat('/bug3/cmd_vel', twist(vx=0.06))
    assert wait(lambda: state(local, 'bug3') == 'walking', timeout=10)
    local.repeat('/bug3/cmd_vel', None)
    # --peers: the host not named sees neither bug2 nor its topics
    assert stranger.count('/bug2/gait_state') == 0 and stranger.count_publishers('/bug2/gait_state') == 0
    # not needed any more: less load for the rest
    robots['ups']['bug3'].stop(timeout=20)
    peering.close()
    stranger.close()


def test_link_down_mid_walk_stops_and_stands_loses_nothing_and_resumes_on_a_new_command(robots, net):
    """The robot's cable is pulled at the switch mid-walk while the operator keeps commanding.
    Times on the robot side are its messages' stamps (one clock on this machine): a loaded
    machine delays what the probes see, not what the robot did."""
    op, local = robots['op'], robots['local']
    g0, c0 = local.count('/bug1/gait_state'), local.count('/bug1/cmd_vel')
    forward = twist(vx=0.06)
    # each command numbered (linear.z: the gait controller does not use it)
    op.repeat('/bug1/cmd_vel', forward, count_in='linear.z')
    assert local.wait_message('/bug1/gait_state', lambda m: m.state == 'walking' and m.vx > 0.03, since=g0)
    time.sleep(1.0)
    net.link_down('robot')
    t_down = time.time()        # no command can reach the robot after this
    # the operator does not know and keeps commanding, as a teleop would
    assert wait(lambda: stamp(local.last('/bug1/gait_state')[1]) > t_down + 3.0, timeout=30)
    outage = [m for _, m in local.take('/bug1/gait_state', g0) if stamp(m) >= t_down]
    # the walk stops within cmd_vel_timeout (the ramp down has begun), then it stands and stays
    after = [m for m in outage if stamp(m) > t_down + CMD_VEL_TIMEOUT + 0.1]
    assert after and after[0].vx < 0.06 - 1e-6, [(round(stamp(m) - t_down, 3), m.vx) for m in outage[:40]]
    assert all(b.vx <= a.vx + 1e-9 for a, b in zip(after, after[1:])), 'decelerating'
    standing = [m for m in after if m.state == 'standing']
    assert standing, [(round(stamp(m) - t_down, 2), round(m.vx, 4), m.state) for m in after[::5]]
    assert stamp(standing[0]) < t_down + CMD_VEL_TIMEOUT + 2.5
    assert all(m.state == 'standing' for m in after if stamp(m) >= stamp(standing[0]))
    # loses nothing: the robot kept running at its rate, no node restarted
    gaps = [stamp(b) - stamp(a) for a, b in zip(outage, outage[1:])]
    assert max(gaps) < 0.5, max(gaps)
    assert 'restart' not in robots['ups']['bug1'].output.split('discovery:', 1)[1]
    # the operator lets go during the outage; the link comes back: the robot stays standing,
    # and none of the commands sent into the dead link is delivered late
    op.repeat('/bug1/cmd_vel', None)
    in_outage = {m.linear.z for t, m in op.sent('/bug1/cmd_vel') if t > t_down}
    assert len(in_outage) > 20
    time.sleep(0.2)
    net.link_up('robot')
    t_up = time.time()
    assert wait(lambda: op.last('/bug1/gait_state')[0] > t_up and op.last('/bug1/odom')[0] > t_up, timeout=20), \
        'the operator does not see the robot again'
    assert wait(lambda: stamp(local.last('/bug1/gait_state')[1]) > t_up + 1.5, timeout=30)
    late = [(round(stamp(m) - t_up, 2), m.state) for _, m in local.take('/bug1/gait_state', g0)
            if stamp(m) > t_down + 3.0 and m.state != 'standing']
    assert not late, f'the robot moved after the link came back, with no new command: {late[:5]}'
    stale = [m.linear.z for _, m in local.take('/bug1/cmd_vel', c0) if m.linear.z in in_outage]
    assert not stale, f'{len(stale)} commands sent during the outage were delivered after it'
    # nothing lost on the way: the pose the operator sees is where the robot stands
    (xo, yo), (xl, yl) = xy(op, 'bug1'), xy(local, 'bug1')
    assert math.hypot(xo - xl, yo - yl) < 1e-3
    # a new command walks it again
    n_again = local.count('/bug1/gait_state')
    op.repeat('/bug1/cmd_vel', forward)
    try:
        assert local.wait_message('/bug1/gait_state', lambda m: m.state == 'walking', since=n_again)
        assert wait(lambda: xy(op, 'bug1')[0] - xo > 0.03, timeout=10), xy(op, 'bug1')[0] - xo
    finally:
        op.repeat('/bug1/cmd_vel', None)
