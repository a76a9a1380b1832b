"""The nodes' prefilled serialized messages (tigerbug.ros.wire) are the messages they replaced:
joint_targets and gait_state of many controller cycles (every gait, standing, walking, sitting,
postures, gait switches) and body_pose of many posture steps, deserialized, field for field and
bit for bit (floats compared as their bytes: NaN phases and the sign of zero included) against the
message objects refilled as the nodes did before."""
import array
import functools
import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.model import JOINT_NAMES
from tigerbug.posture import PostureController
from tigerbug.ros.convert import joint_positions, set_pose
from tigerbug.ros.wire import JointStateWire, Prefilled
from tigerbug_control.gait_controller import GaitStateWire
from tigerbug_control.posture_controller import BodyPoseWire
from tigerbug_msgs.msg import GaitState


@functools.lru_cache(maxsize=None)
def typestore(msgtype: str):
    from tigerbug.cli.record import typestore_for
    return typestore_for([msgtype])


def strict(raw: bytes, msgtype: str) -> None:
    """The bytes are exactly one CDR message of ``msgtype`` (rosbags' reader refuses trailing
    bytes, as a bag tool would)."""
    typestore(msgtype).deserialize_cdr(raw, msgtype)


def same(a, b) -> bool:
    """Equal messages, floats bit for bit (NaN and -0.0 included)."""
    for name in a.get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if hasattr(x, 'get_fields_and_field_types'):
            if not same(x, y):
                return False
        elif isinstance(x, float) or isinstance(x, np.ndarray) and x.dtype == np.float64 or isinstance(x, array.array):
            if np.asarray(x, dtype=np.float64).tobytes() != np.asarray(y, dtype=np.float64).tobytes():
                return False
        elif isinstance(x, np.ndarray):
            if x.dtype != y.dtype or not np.array_equal(x, y):
                return False
        elif type(x) is not type(y) or x != y:
            return False
    return True


def old_gait_state(out, stamp, frame_id):
    gs = GaitState()
    gs.header.stamp = stamp
    gs.header.frame_id = frame_id
    gs.gait = out.gait
    gs.leg_mode = out.modes
    gs.restrictedness = out.restrictedness
    gs.cycle = int(out.cycle)
    gs.pattern = out.pattern
    gs.stability_margin = float(out.stability_margin)
    gs.state = out.state
    gs.vx, gs.vy, gs.wz = out.velocity
    gs.phase = out.phase
    gs.converged_cycle = int(out.converged_cycle)
    return gs


def outputs(gait):
    """Controller outputs of a run through every state, with postures and cmd_vel changes."""
    c = Controller(ControllerConfig(gait=gait, stand_time=0.3))
    t = 0.0
    for i in range(900):
        if i == 5:
            c.request_stand()
        if 60 <= i < 700:
            c.set_cmd_vel(0.08 * math.cos(i / 50), 0.03 * math.sin(i / 70), 0.3 * math.sin(i / 90), t)
        if i % 40 == 0:
            c.set_body_pose(BodyPose(0.0, 0.005 * math.sin(i), -0.004, 0.05 * math.sin(i / 3), -0.04, 0.0))
        if i == 400 and gait != 'free':
            c.set_gait('free')
        if i == 760:
            c.request_sit()
        yield c.tick(t), Time(sec=int(1_700_000_000 + t), nanosec=int((t % 1.0) * 1e9))
        t += 0.02


@pytest.mark.parametrize('gait', ['tripod', 'ripple', 'wave', 'free'])
def test_joint_targets_and_gait_state_bytes_are_the_refilled_messages(gait):
    joints, states = JointStateWire(), GaitStateWire('bug1/base_link')
    seen = set()
    n = 0
    for out, stamp in outputs(gait):
        js = JointState(name=list(JOINT_NAMES))
        js.header.stamp = stamp
        js.position = joint_positions(out.angles)
        raw_js = joints.serialized(stamp, list(JOINT_NAMES), joint_positions(out.angles))
        raw_gs = states.serialized(out, stamp)
        assert same(deserialize_message(raw_js, JointState), js)
        if n % 50 == 0 or out.state != 'walking':
            strict(raw_js, 'sensor_msgs/msg/JointState')
            strict(raw_gs, 'tigerbug_msgs/msg/GaitState')
        new = deserialize_message(raw_gs, GaitState)
        assert same(new, old_gait_state(out, stamp, 'bug1/base_link')), (new, out)
        seen.add(out.state)
        n += 1
    assert n == 900 and {'resting', 'rising', 'walking', 'sitting'} <= seen, seen


def test_body_pose_bytes_are_the_refilled_message():
    wire = BodyPoseWire('base_link')
    core = PostureController()
    rng = np.random.default_rng(3)
    poses = [BodyPose(), BodyPose(-0.0, 0.0, -0.0, -0.0, 0.0, -0.0)]
    for i in range(3000):
        core.update_attitude(*(rng.normal(0, 0.05, 2).tolist()), 0.02)
        if i % 300 == 0:
            core.set_command(BodyPose(*(rng.normal(0, 1, 6) * [0.01, 0.01, 0.01, 0.1, 0.1, 0.3]).tolist()))
        poses.append(core.step(0.02).pose)
    for k, pose in enumerate(poses):
        stamp = Time(sec=k, nanosec=(k * 7919) % 1_000_000_000)
        msg = PoseStamped()
        msg.header.frame_id = 'base_link'
        msg.header.stamp = stamp
        set_pose(msg.pose, pose)
        raw = wire.serialized(pose, stamp)
        assert same(deserialize_message(raw, PoseStamped), msg), pose
        if k % 100 == 0:
            strict(raw, 'geometry_msgs/msg/PoseStamped')


def test_cdr_size_is_the_length_of_the_stream():
    from rosbags.typesys import Stores, get_typestore
    from tigerbug.ros.wire import cdr_size
    store = get_typestore(Stores.ROS2_JAZZY)
    for names in ([], ['a'], ['ab', 'abc', 'abcd', 'abcde'], list(JOINT_NAMES)):
        for frame in ('', 'x', 'bug1/base_link'):
            js = JointState(name=names, position=[0.5] * len(names), velocity=[1.0] * (len(names) % 3))
            js.header.frame_id = frame
            ref = store.types['sensor_msgs/msg/JointState'](
                header=store.types['std_msgs/msg/Header'](
                    stamp=store.types['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id=frame),
                name=names, position=np.full(len(names), 0.5), velocity=np.ones(len(names) % 3),
                effort=np.zeros(0))
            assert 4 + cdr_size(js) == len(store.serialize_cdr(ref, 'sensor_msgs/msg/JointState')), (names, frame)
    for gait, pattern, state in [('tripod', '', 'resting'), ('free', 'tripod', 'walking'), ('ripple', 'ab', 'x')]:
        gs = GaitState(gait=gait, pattern=pattern, state=state)
        strict(Prefilled(gs, GaitStateWire.FIELDS).serialized([0, 0, bytes(6), bytes(48), 0, 0.0, 0.0, 0.0, 0.0,
                                                                 bytes(48), 0]), 'tigerbug_msgs/msg/GaitState')


def test_prefilled_leaves_the_template_message_as_it_was_and_refuses_what_it_cannot_patch():
    js = JointState(name=['a', 'b'], position=[1.0, 2.0])
    wire = Prefilled(js, [('header.stamp.sec', 'i'), ('position', '2d')])
    assert list(js.position) == [1.0, 2.0] and js.header.stamp.sec == 0
    assert list(deserialize_message(wire.serialized([3, [4.0, 5.0]]), JointState).position) == [4.0, 5.0]
    with pytest.raises(ValueError, match='bytes expected'):
        wire.serialized([3, b'\0' * 8])
    with pytest.raises(ValueError, match='serialized length'):
        Prefilled(JointState(position=[1.0]), [('position', '2d')])
