"""tigerbug_msgs is built with rosidl and usable from rclpy over DDS."""
import math

from std_srvs.srv import Trigger  # noqa: F401  (same underlay as the message package)
from tigerbug_msgs.msg import GaitState
from tigerbug_msgs.srv import SetGait


def test_gait_state_fields_match_interface():
    m = GaitState()
    assert GaitState.STANCE == 0 and GaitState.SWING == 1
    assert len(m.leg_mode) == 6 and len(m.restrictedness) == 6
    for field in ('header', 'gait', 'leg_mode', 'restrictedness', 'cycle', 'pattern', 'stability_margin'):
        assert hasattr(m, field)


def test_gait_state_round_trip_over_dds(ros_probe):
    got = ros_probe.subscribe(GaitState, 'gait_state')
    pub = ros_probe.publisher(GaitState, 'gait_state')
    m = GaitState(gait='free', leg_mode=[0, 1, 0, 1, 0, 1], restrictedness=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
                  cycle=2**40, pattern='tripod', stability_margin=0.042)

    def published():
        pub.publish(m)
        return bool(got)
    assert ros_probe.wait_for(published, 10)
    r = got[0]
    assert r.gait == 'free' and list(r.leg_mode) == [0, 1, 0, 1, 0, 1]
    assert list(r.restrictedness) == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    assert r.cycle == 2**40 and r.pattern == 'tripod' and math.isclose(r.stability_margin, 0.042)


def test_set_gait_service_over_dds(ros_probe):
    calls = []

    def handle(req, resp):
        calls.append(req.gait)
        resp.success = req.gait in ('tripod', 'ripple', 'wave', 'free')
        resp.message = 'switched to ' + req.gait if resp.success else 'unknown gait ' + req.gait
        return resp
    ros_probe.node.create_service(SetGait, 'gait_controller/set_gait', handle)
    ok = ros_probe.call(SetGait, 'gait_controller/set_gait', SetGait.Request(gait='wave'))
    bad = ros_probe.call(SetGait, 'gait_controller/set_gait', SetGait.Request(gait='gallop'))
    assert ok.success and ok.message == 'switched to wave'
    assert not bad.success and 'gallop' in bad.message
    assert calls == ['wave', 'gallop']


def test_foot_contacts_fields():
    from tigerbug_msgs.msg import FootContacts
    m = FootContacts(contact=[True, False] * 3, force=[1.0, 0.0, 2.0, 0.0, 3.0, 0.0])
    assert len(m.contact) == 6 and len(m.force) == 6 and hasattr(m, 'header')
    assert list(m.contact) == [True, False] * 3 and m.force[4] == 3.0
