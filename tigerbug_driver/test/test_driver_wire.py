"""ssc32_driver's joint_states as prefilled serialized bytes (JointStateWire) are the messages it
refilled before: for subsets of the servos changing now and then (servos off, none driven),
deserialized and compared field for field, the positions bit for bit."""
import array
import random

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from tigerbug.model import JOINT_NAMES
from tigerbug.ros.wire import JointStateWire


def refilled(msg, stamp, names, angles):
    """The node's former _fill: stamp, names when they change, positions."""
    msg.header.stamp = stamp
    if msg.name != names:
        msg.name = list(names)
    msg.position = array.array('d', angles)
    return msg


def test_joint_states_bytes_are_the_refilled_messages():
    rng = random.Random(7)
    wire, msg = JointStateWire(), JointState()
    names = list(JOINT_NAMES)
    for k in range(3000):
        if k % 250 == 0:
            names = [n for n in JOINT_NAMES if rng.random() < 0.7] if k else list(JOINT_NAMES)
        if k == 2000:
            names = []
        angles = [rng.uniform(-2.0, 2.0) * (k % 3 != 1) * (-1.0 if k % 7 == 0 else 1.0) for _ in names]
        stamp = Time(sec=1_800_000_000 + k, nanosec=rng.randrange(1_000_000_000))
        new = deserialize_message(wire.serialized(stamp, list(names), angles), JointState)
        old = refilled(msg, stamp, list(names), angles)
        assert new.header == old.header and new.name == old.name
        assert new.position.tobytes() == old.position.tobytes() and len(new.velocity) == len(new.effort) == 0
        if k % 100 == 0:        # exactly one message (a bag tool refuses trailing bytes)
            from rosbags.typesys import Stores, get_typestore
            get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(wire.serialized(stamp, list(names), angles),
                                                             'sensor_msgs/msg/JointState')
