"""Fuzz: generated malformed and extreme messages (hypothesis) on every subscriber of ONE running
graph (`tigerbug up --sim`), while it walks. Invariants over the whole run:

- no crash: every node still runs, none exited or was restarted, no traceback;
- no joint target outside the Table 1 limits (the controller's joint_targets, the driver's
  joint_states);
- no two neighbours in swing (gait_state);
- no snap: no controller joint target moves faster than max_joint_speed between two cycles;
- no fall of the virtual robot (its diagnostics count falls; the physics-based MuJoCo body).

The probe marks what it publishes itself (frame_id 'fuzz') so that its own joint_targets and
gait_state are told apart from the graph's.
"""
import math
import re
import shutil
import signal

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Pose, PoseStamped, Twist
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String
from tigerbug_msgs.msg import FootContacts, GaitState
from tigerbug_msgs.srv import SetGait

from tigerbug.model import JOINT_NAMES, TIGERBUG
from tigerbug_testing import NodeProcess, ros_domain, ros_probe  # noqa: F401

NODES = ('virtual_tigerbug', 'ssc32_driver', 'state_publisher', 'posture_controller', 'gait_controller')
LIMITS = {'hip': TIGERBUG.joint_limits[0], 'knee': TIGERBUG.joint_limits[1], 'ankle': TIGERBUG.joint_limits[2]}
CAP = math.radians(545.5) / 50.0 + 1e-6          # rad per 50 Hz cycle
EXAMPLES = 120

extreme = st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=64),
                    st.sampled_from([0.0, -0.0, 1e308, -1e308, 1e-300, 10.0, -10.0, 1.5, 3.0]),
                    st.floats(-0.3, 0.3))
names = st.one_of(st.just(list(JOINT_NAMES)), st.lists(st.sampled_from(list(JOINT_NAMES) + ['leg9_hip', '', 'x' * 300]),
                                                       max_size=20))


def fill(msg, fields, values):
    for f, v in zip(fields, values):
        obj = msg
        *path, last = f.split('.')
        for p in path:
            obj = getattr(obj, p)
        setattr(obj, last, float(v))
    return msg


TWIST = ('linear.x', 'linear.y', 'linear.z', 'angular.x', 'angular.y', 'angular.z')
POSE = ('position.x', 'position.y', 'position.z', 'orientation.x', 'orientation.y', 'orientation.z',
        'orientation.w')
IMU = ('orientation.x', 'orientation.y', 'orientation.z', 'orientation.w', 'angular_velocity.x',
       'linear_acceleration.x', 'linear_acceleration.z')

message = st.one_of(
    st.tuples(st.just('cmd_vel'), st.lists(extreme, min_size=6, max_size=6)),
    st.tuples(st.just('body_pose_cmd'), st.lists(extreme, min_size=7, max_size=7)),
    st.tuples(st.just('body_pose'), st.lists(extreme, min_size=7, max_size=7)),
    st.tuples(st.just('imu'), st.lists(extreme, min_size=7, max_size=7)),
    st.tuples(st.just('joint_targets'), st.tuples(names, st.lists(extreme, max_size=20))),
    st.tuples(st.just('joint_states'), st.tuples(names, st.lists(extreme, max_size=20))),
    st.tuples(st.just('gait_state'), st.tuples(st.text(max_size=20), st.lists(st.integers(0, 255), max_size=8))),
    st.tuples(st.just('foot_contacts'), st.tuples(st.lists(st.booleans(), min_size=6, max_size=6),
                                                  st.lists(extreme, min_size=6, max_size=6))),
    st.tuples(st.just('servo_power'), st.one_of(st.sampled_from(['relaxed', 'powered', 'disconnected']),
                                                st.text(max_size=30))),
    st.tuples(st.just('robot_description'), st.one_of(st.text(max_size=200),
                                                      st.just('<robot name="x"><link name="a"/></robot>'))),
    st.tuples(st.just('set_gait'), st.one_of(st.sampled_from(['tripod', 'ripple', 'wave', 'free']),
                                             st.text(max_size=40))),
)


def test_fuzz_every_subscriber_of_the_running_graph(ros_domain, ros_probe):
    exe = shutil.which('tigerbug')
    assert exe
    # The MuJoCo body (the default physics): servo lag, inertia, friction. A leg lifts only once
    # its neighbours' touchdown is complete (issue 18 point 4: foot contact, else the servo lag).
    up = NodeProcess([exe, 'up', '--sim', '--gait', 'tripod'], env=ros_domain.env(), name='up')
    probe = ros_probe
    try:
        for name in NODES:
            up.wait_for_output(rf'started {name} \(pid \d+\)', timeout=60)
        targets = probe.subscribe(JointState, 'joint_targets')
        states = probe.subscribe(JointState, 'joint_states')
        gait = probe.subscribe(GaitState, 'gait_state')
        diags = probe.subscribe(DiagnosticArray, 'diagnostics')
        assert probe.wait_for(lambda: gait and gait[-1].state in ('standing', 'walking'), 60), up.output
        # the publishers only now: a joint_targets publisher before the controller starts is a rival
        latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pubs = {
            'cmd_vel': probe.publisher(Twist, 'cmd_vel'),
            'body_pose_cmd': probe.publisher(Pose, 'body_pose_cmd'),
            'body_pose': probe.publisher(PoseStamped, 'body_pose'),
            'imu': probe.publisher(Imu, 'imu', qos_profile_sensor_data),
            'joint_targets': probe.publisher(JointState, 'joint_targets'),
            'joint_states': probe.publisher(JointState, 'joint_states'),
            'gait_state': probe.publisher(GaitState, 'gait_state'),
            'foot_contacts': probe.publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data),
            'servo_power': probe.publisher(String, 'servo_power', latched),
            'robot_description': probe.publisher(String, 'robot_description', latched),
        }
        client = probe.node.create_client(SetGait, 'gait_controller/set_gait')
        walk = Twist()
        walk.linear.x = 0.08
        walk.angular.z = 0.2

        @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(message)
        def publish(item):
            topic, data = item
            if topic == 'cmd_vel':
                pubs[topic].publish(fill(Twist(), TWIST, data))
            elif topic == 'body_pose_cmd':
                pubs[topic].publish(fill(Pose(), POSE, data))
            elif topic == 'body_pose':
                msg = PoseStamped()
                msg.header.frame_id = 'fuzz'
                pubs[topic].publish(fill(msg, ['pose.' + f for f in POSE], data))
            elif topic == 'imu':
                pubs[topic].publish(fill(Imu(), IMU, data))
            elif topic in ('joint_targets', 'joint_states'):
                msg = JointState(name=list(data[0]), position=[float(x) for x in data[1]])
                msg.header.frame_id = 'fuzz'
                pubs[topic].publish(msg)
            elif topic == 'gait_state':
                msg = GaitState(gait=data[0], leg_mode=list(data[1]))
                msg.header.frame_id = 'fuzz'
                pubs[topic].publish(msg)
            elif topic == 'foot_contacts':
                msg = FootContacts(contact=list(data[0]), force=[float(x) for x in data[1]])
                msg.header.frame_id = 'fuzz'
                pubs[topic].publish(msg)
            elif topic in ('servo_power', 'robot_description'):
                pubs[topic].publish(String(data=data))
            elif topic == 'set_gait' and client.service_is_ready():
                client.call_async(SetGait.Request(gait=data))
            pubs['cmd_vel'].publish(walk)            # and keep walking between the hostile ones
            probe.spin_for(0.03)

        publish()
        pubs['servo_power'].publish(String(data='powered'))
        for _ in range(40):                       # 2 s more of walking after the storm
            pubs['cmd_vel'].publish(walk)
            probe.spin_for(0.05)
        # every node still up, nothing restarted, no traceback
        assert not re.search(r'exited|restarted|Traceback', up.output), up.output[-4000:]
        assert up.proc.poll() is None
    finally:
        code = up.stop(signal.SIGINT, timeout=30)
    assert code == 0, up.output[-4000:]

    own = [m for m in targets if m.header.frame_id != 'fuzz']
    assert len(own) > 200
    prev = prev_t = None
    for m in own:
        assert list(m.name) == list(JOINT_NAMES)
        for n, a in zip(m.name, m.position):
            lim = LIMITS[n.split('_')[1]]
            assert lim.lower - 1e-9 <= a <= lim.upper + 1e-9, (n, a)
        t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        if prev is not None:
            # cycles between the two (a message the probe missed under load is not a jump)
            cycles = max(1, round((t - prev_t) * 50.0))
            step = max(abs(a - b) for a, b in zip(m.position, prev))
            assert step <= CAP * cycles, f'a joint target moved {step:.3f} rad in {cycles} cycle(s)'
        prev, prev_t = m.position, t
    for m in states:
        if m.header.frame_id == 'fuzz':
            continue
        for n, a in zip(m.name, m.position):
            lim = LIMITS[n.split('_')[1]]
            assert math.isnan(a) or lim.lower - 0.004 <= a <= lim.upper + 0.004, (n, a)
    for g in gait:
        if g.header.frame_id == 'fuzz':
            continue
        modes = list(g.leg_mode)
        assert not any(modes[k] == 1 and modes[(k + 1) % 6] == 1 for k in range(6)), modes
    body = [s for d in diags for s in d.status if s.name.startswith('virtual_tigerbug') and 'body' in s.name]
    assert body, 'no virtual_tigerbug body diagnostics'
    falls = {kv.key: kv.value for kv in body[-1].values}['falls']
    assert falls == '0', body[-1]
