"""gait_controller subscribes foot_contacts (tigerbug_msgs/FootContacts, sensor QoS, best effort as
virtual_tigerbug publishes it) and hands it to the core: over real rclpy topics, the published
gait_state.stability_margin counts only the stance feet that touch; contacts that stop arriving go
stale (blind again); use_foot_contacts:=true uses them, the default (false) ignores them and does not
even subscribe (a 50 Hz topic nobody reads costs CPU), switching it at run time subscribes or
unsubscribes; a message with a NaN force is refused (logged) and changes nothing; a stamped message
(the time of the state it describes) is matched to the joint targets that state can reflect, and
one describing a state older than foot_contacts_max_age is ignored."""
import time

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import qos_profile_sensor_data

from tigerbug_msgs.msg import FootContacts


def _publish_for(node, pub, contact, seconds, bad=False, age=None):
    """Publish ``contact`` at 20 Hz for ``seconds``; with ``bad`` each message is followed by one
    saying every foot touches but with a NaN force (to be refused); with ``age`` (s) stamped that
    long before now (the state it describes), else unstamped."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        msg = FootContacts(contact=list(contact), force=[5.0] * 6)
        if age is not None:
            stamp = node.probe.node.get_clock().now().nanoseconds * 1e-9 - age
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), int((stamp % 1.0) * 1e9)
        pub.publish(msg)
        if bad:
            pub.publish(FootContacts(contact=[True] * 6, force=[5.0] * 5 + [float('nan')]))
        node.probe.spin_for(0.05)


def _margin(node):
    return node.states[-1].stability_margin


def test_the_margin_counts_only_touching_feet_and_stale_contacts_are_dropped(gait_controller):
    node = gait_controller('use_foot_contacts:=true')
    pub = node.probe.publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data)
    _publish_for(node, pub, [True] * 6, 1.0)
    assert _margin(node) > 0.05
    half = [True, True, True, False, False, False]         # legs 4-6 lost their contact
    _publish_for(node, pub, half, 1.0)
    assert _margin(node) < 0.0, node.states[-1]
    n = len(node.states)
    _publish_for(node, pub, half, 1.0, bad=True)            # the NaN ones are refused: no change
    assert all(m.stability_margin < 0.0 for m in list(node.states)[n + 5:])
    node.probe.spin_for(1.0)                                # no more contacts: stale after 0.2 s, blind
    assert _margin(node) > 0.05
    assert 'foot_contacts ignored' in node.proc.output


def test_use_foot_contacts_false_ignores_them(gait_controller):
    node = gait_controller()                    # the default: use_foot_contacts false
    pub = node.probe.publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data)
    _publish_for(node, pub, [True, True, True, False, False, False], 1.0)
    assert _margin(node) > 0.05


def _subscribed(node, seconds=10.0):
    """Whether gait_controller subscribes foot_contacts, once the graph agrees for 1 s."""
    def ours():
        infos = node.probe.node.get_subscriptions_info_by_topic('foot_contacts')
        return any(i.node_name == 'gait_controller' for i in infos)
    end = time.monotonic() + seconds
    last, since = ours(), time.monotonic()
    while time.monotonic() < end and time.monotonic() - since < 1.0:
        node.probe.spin_for(0.1)
        now = ours()
        if now != last:
            last, since = now, time.monotonic()
    return last


def test_foot_contacts_are_subscribed_only_while_used_and_switch_at_run_time(gait_controller):
    node = gait_controller()                    # the default: use_foot_contacts false
    assert not _subscribed(node)
    pub = node.probe.publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data)

    def use(on):
        req = SetParameters.Request(parameters=[ParameterMsg(name='use_foot_contacts', value=ParameterValue(
            type=ParameterType.PARAMETER_BOOL, bool_value=on))])
        assert node.probe.call(SetParameters, 'gait_controller/set_parameters', req, timeout=20.0).results[0].successful
    use(True)
    assert _subscribed(node)
    half = [True, True, True, False, False, False]
    _publish_for(node, pub, half, 1.0)
    assert _margin(node) < 0.0, node.states[-1]           # heard and used
    use(False)
    assert not _subscribed(node)
    _publish_for(node, pub, half, 1.0)
    assert _margin(node) > 0.05                           # blind again


def test_late_stamped_contacts_are_matched_and_too_old_ones_ignored(gait_controller):
    """Stamped 80 ms before they are sent (four cycles at 50 Hz: later than the targets' latency,
    foot_contacts_latency) the contacts are used; stamped 0.5 s before (older than foot_contacts_max_age,
    0.3 s, before the last targets) they are ignored: blind."""
    node = gait_controller('use_foot_contacts:=true')
    pub = node.probe.publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data)
    half = [True, True, True, False, False, False]
    _publish_for(node, pub, half, 1.0, age=0.5)
    assert _margin(node) > 0.05                             # too old: ignored
    _publish_for(node, pub, half, 1.0, age=0.08)
    assert _margin(node) < 0.0, node.states[-1]             # late, matched and used
