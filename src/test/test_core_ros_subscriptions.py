"""tigerbug.ros.subscriptions: a callback(msg, info) gets each message and its MessageInfo on the
events executor (what every node spins on) and on rclpy's wait-set executor alike."""
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from std_msgs.msg import String

from tigerbug.ros.subscriptions import subscribe_with_info
from tigerbug_testing import ros_domain  # noqa: F401


@pytest.mark.parametrize('executor', [EventsExecutor, SingleThreadedExecutor])
def test_the_callback_gets_the_message_and_its_sequence_numbers(ros_domain, executor):
    import rclpy
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain.id)
    try:
        node = rclpy.create_node('subscriptions_test', context=context)
        got = []
        subscribe_with_info(node, String, 'chatter', lambda msg, info: got.append((msg, info)), 10)
        pub = node.create_publisher(String, 'chatter', 10)
        ex = executor(context=context)
        ex.add_node(node)
        for i in range(200):
            if len(got) >= 3:
                break
            pub.publish(String(data=f'm{i}'))
            ex.spin_once(timeout_sec=0.05)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.02)
        assert len(got) >= 3, got
        assert all(isinstance(m, String) for m, _ in got)
        seqs = [info['publication_sequence_number'] for _, info in got]
        assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs) and seqs[0] >= 1, seqs
        assert [int(m.data[1:]) for m, _ in got] == [s - 1 for s in seqs]    # the info is this message's
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
