"""`tigerbug record`: a real rosbag2 bag, read back with rosbags, every topic and count intact.

The recorder runs as the installed `tigerbug` command in its own process; a probe node publishes
on every topic of docs/interface.md (imu best-effort, as sensor drivers do) and the bag is read back with
rosbags' AnyReader *without* a type store of our own: only the definitions embedded in the bag.
"""
import json
import os
import math
import signal

from geometry_msgs.msg import Pose, PoseStamped, Twist
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.qos import qos_profile_sensor_data
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String
from tigerbug_msgs.msg import GaitState

from tigerbug.ros.ament import share_directory
from tigerbug.model import JOINT_NAMES
from tigerbug.cli.record import DEFAULT_TOPICS
from tigerbug_testing import NodeProcess, ros_domain, ros_probe, tigerbug_exe  # noqa: F401


def sample(topic, i):
    if topic == 'cmd_vel':
        m = Twist()
        m.linear.x = 0.001 * i
        return m
    if topic == 'body_pose_cmd':
        m = Pose()
        m.position.z = 0.01 * i
        return m
    if topic == 'imu':
        m = Imu()
        m.orientation.w = 1.0
        m.linear_acceleration.z = 9.81 + i
        return m
    if topic == 'body_pose':
        return PoseStamped()
    if topic in ('joint_targets', 'joint_states'):
        return JointState(name=list(JOINT_NAMES), position=[0.01 * i] * 18)
    if topic == 'gait_state':
        return GaitState(gait='free', leg_mode=[i % 2] * 6, restrictedness=[0.1 * k for k in range(6)],
                         cycle=i, pattern='tripod' if i > 5 else '', stability_margin=0.05)
    if topic in ('odom', 'ground_truth/odom'):
        m = Odometry()
        m.pose.pose.position.x = 0.002 * i
        return m
    if topic == 'diagnostics':
        return DiagnosticArray(status=[DiagnosticStatus(name='probe', message=str(i))])
    raise KeyError(topic)


def publish_all(probe, pubs, counts):
    assert probe.wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 30), \
        {t: p.get_subscription_count() for t, p in pubs.items()}
    for i in range(max(counts.values())):
        for topic, pub in pubs.items():
            if i < counts[topic]:
                pub.publish(sample(topic, i))
        probe.spin_for(0.004)
    for topic, pub in pubs.items():
        if topic != 'imu':            # best effort: no acknowledgements to wait for
            assert pub.wait_for_all_acked(Duration(seconds=10)), topic


def read_bag(path):
    with AnyReader([path]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        digests = {c.msgtype: c.digest for c in reader.connections}
        messages = {}
        for conn, _stamp, raw in reader.messages():
            messages.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return counts, types, digests, messages


def test_every_interface_topic_is_recorded_and_read_back_with_rosbags(ros_domain, ros_probe, tmp_path):
    bag = tmp_path / 'walk'
    rec = NodeProcess([tigerbug_exe(), 'record', str(bag)], env=ros_domain.env(), name='recorder')
    try:
        rec.wait_for_output(r'recording /cmd_vel', timeout=30)
        types = {topic: type(sample(topic, 0)) for topic in DEFAULT_TOPICS}
        pubs = {topic: ros_probe.publisher(t, topic, qos_profile_sensor_data if topic == 'imu' else 100)
                for topic, t in types.items()}
        counts = {topic: 20 + 3 * k for k, topic in enumerate(DEFAULT_TOPICS)}
        publish_all(ros_probe, pubs, counts)
    finally:
        code = rec.stop(signal.SIGINT, timeout=20)
    assert code == 0, rec.output
    assert f'wrote {sum(counts.values())} messages' in rec.output

    got_counts, got_types, digests, messages = read_bag(bag)
    assert got_counts == {'/' + t: n for t, n in counts.items()}
    assert got_types == {'/' + t: msgtype for t, msgtype in DEFAULT_TOPICS.items()}
    gait = messages['/gait_state']
    assert [m.cycle for m in gait] == list(range(counts['gait_state']))
    assert gait[7].pattern == 'tripod' and gait[7].gait == 'free' and list(gait[3].leg_mode) == [1] * 6
    assert math.isclose(gait[0].restrictedness[5], 0.5) and math.isclose(gait[0].stability_margin, 0.05)
    assert messages['/joint_states'][4].name == list(JOINT_NAMES)
    assert math.isclose(messages['/odom'][-1].pose.pose.position.x, 0.002 * (counts['odom'] - 1))
    # The embedded definition hashes exactly as rosidl hashed the installed GaitState.
    rosidl = json.loads((share_directory('tigerbug_msgs') / 'msg' / 'GaitState.json').read_text())
    assert digests['tigerbug_msgs/msg/GaitState'] == rosidl['type_hashes'][0]['hash_string']
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))


def test_sqlite3_storage_named_topics_and_discovered_types(ros_domain, ros_probe, tmp_path):
    bag = tmp_path / 'few'
    rec = NodeProcess([tigerbug_exe(), 'record', str(bag), 'gait_state', 'chatter', 'notes:std_msgs/msg/String',
                       '--storage', 'sqlite3'], env=ros_domain.env(), name='recorder')
    try:
        rec.wait_for_output(r'recording /gait_state, /chatter, /notes', timeout=30)
        gait = ros_probe.publisher(GaitState, 'gait_state', 100)
        chatter = ros_probe.publisher(String, 'chatter', 100)      # type found by discovery
        notes = ros_probe.publisher(String, 'notes', 100)
        odom = ros_probe.publisher(Odometry, 'odom', 100)           # not asked for
        assert ros_probe.wait_for(lambda: all(p.get_subscription_count() for p in (gait, chatter, notes)), 30)
        for i in range(30):
            gait.publish(GaitState(cycle=i))
            chatter.publish(String(data=f'c{i}'))
            notes.publish(String(data=f'n{i}'))
            odom.publish(Odometry())
            ros_probe.spin_for(0.004)
        for p in (gait, chatter, notes):
            assert p.wait_for_all_acked(Duration(seconds=10))
    finally:
        code = rec.stop(signal.SIGINT, timeout=20)
    assert code == 0, rec.output
    counts, types, _, messages = read_bag(bag)
    assert counts == {'/gait_state': 30, '/chatter': 30, '/notes': 30}
    assert types['/chatter'] == 'std_msgs/msg/String'
    assert [m.data for m in messages['/chatter']] == [f'c{i}' for i in range(30)]
    assert list(bag.glob('*.db3'))


def test_record_refuses_an_existing_directory_and_an_unknown_type(tmp_path):
    import subprocess
    (tmp_path / 'exists').mkdir()
    out = subprocess.run([tigerbug_exe(), 'record', str(tmp_path / 'exists')], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 1 and 'exists already' in out.stderr
    out = subprocess.run([tigerbug_exe(), 'record', str(tmp_path / 'new'), 'x:nosuch_msgs/msg/Thing'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1 and 'no message definition for nosuch_msgs/msg/Thing' in out.stderr
    assert not (tmp_path / 'new').exists()


def test_a_killed_recorder_loses_at_most_the_last_second(ros_domain, ros_probe, tmp_path):
    """SIGKILL mid-recording, both storages: what arrived more than ~1 s before the kill is in the
    bag, which rosbags reads as it is (no recovery step)."""
    import os
    import time
    bags = {'mcap': tmp_path / 'killed_mcap', 'sqlite3': tmp_path / 'killed_db3'}
    recs = {s: NodeProcess([tigerbug_exe(), 'record', str(b), 'gait_state', '--storage', s],
                           env=ros_domain.env(), name=f'rec-{s}') for s, b in bags.items()}
    for rec in recs.values():
        rec.wait_for_output(r'recording /gait_state', timeout=30)
    pub = ros_probe.publisher(GaitState, 'gait_state', 100)
    assert ros_probe.wait_for(lambda: pub.get_subscription_count() >= 2, 30)
    sent = []                       # (time, cycle)
    t_end = time.monotonic() + 3.5
    i = 0
    while time.monotonic() < t_end:
        pub.publish(GaitState(cycle=i))
        sent.append((time.monotonic(), i))
        i += 1
        ros_probe.spin_for(0.02)
    killed_at = time.monotonic()
    for rec in recs.values():
        os.kill(rec.proc.pid, signal.SIGKILL)
        rec.proc.wait(10)
    for storage, bag in bags.items():
        counts, _, _, messages = read_bag(bag)
        cycles = [m.cycle for m in messages['/gait_state']]
        assert cycles == list(range(len(cycles))), storage            # in order, none missing
        must = [c for t, c in sent if t < killed_at - 1.5]            # 1 s split + the last flush
        assert len(cycles) >= len(must), (storage, len(cycles), len(must))
        assert counts['/gait_state'] == len(cycles)


def test_record_to_a_read_only_or_invalid_path_is_a_one_line_error(tmp_path):
    import subprocess
    (tmp_path / 'file.txt').write_text('x')
    cases = [(tmp_path / 'no' / 'such' / 'bag', 'does not exist'), (tmp_path / 'file.txt' / 'bag', 'does not exist'),
             ('/proc/tigerbug_bag', 'cannot create the bag')]      # read-only even for root
    if os.geteuid() != 0:
        ro = tmp_path / 'ro'
        ro.mkdir(mode=0o500)
        cases.append((ro / 'bag', 'is not writable'))
    for target, words in cases:
        out = subprocess.run([tigerbug_exe(), 'record', str(target), '--duration', '5'], capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 1, out
        assert words in out.stderr, out.stderr
        assert 'Traceback' not in out.stderr and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_record_warns_of_silent_topics_follows_the_namespace_and_fails_when_empty(ros_domain, ros_probe, tmp_path):
    """Under --namespace the relative names are the namespace's; a topic nobody publishes is said
    (once, and again when it gets a publisher); a bag with no message at all makes the command exit 1, saying so."""
    bag = tmp_path / 'ns'
    gait = ros_probe.publisher(GaitState, '/bug1/gait_state', 100)         # there before the recorder
    other = ros_probe.publisher(GaitState, '/gait_state', 100)             # another namespace: not ours
    rec = NodeProcess([tigerbug_exe(), 'record', str(bag), 'gait_state', 'chatter:std_msgs/msg/String',
                       '--namespace', 'bug1'], env=ros_domain.env(), name='recorder')
    try:
        rec.wait_for_output(r'recording /bug1/gait_state, /bug1/chatter', timeout=30)
        assert ros_probe.wait_for(lambda: gait.get_subscription_count() > 0, 30)
        for i in range(10):
            gait.publish(GaitState(cycle=i))
            other.publish(GaitState(cycle=100 + i))
            ros_probe.spin_for(0.01)
        assert gait.wait_for_all_acked(Duration(seconds=10))
        rec.wait_for_output(r'nobody publishes /bug1/chatter \(yet\)', timeout=20)
    finally:
        code = rec.stop(signal.SIGINT, timeout=20)
    assert code == 0, rec.output
    assert 'nobody publishes /bug1/gait_state' not in rec.output
    assert 'warning: no message on /bug1/chatter' in rec.output
    counts, _, _, messages = read_bag(bag)
    assert counts == {'/bug1/gait_state': 10} and [m.cycle for m in messages['/bug1/gait_state']] == list(range(10))

    empty = NodeProcess([tigerbug_exe(), 'record', str(tmp_path / 'empty'), 'nothing:std_msgs/msg/String',
                         '--duration', '12'], env=ros_domain.env(), name='recorder')
    empty.wait_for_output(r'nobody publishes /nothing \(yet\)', timeout=40)
    late = ros_probe.publisher(String, '/nothing', 10)                     # appears, says nothing
    empty.wait_for_output(r'/nothing has a publisher now', timeout=20)
    assert empty.proc.wait(60) == 1, empty.output
    empty.stop()
    ros_probe.node.destroy_publisher(late)
    assert 'wrote no message: nobody published on /nothing' in empty.output
