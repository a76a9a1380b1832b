"""gait_controller through real rclpy topics: cmd_vel in x, y, yaw and x + yaw makes the feet
(forward kinematics of the published joint_targets) walk a correct tripod, ripple and wave: the
stance feet stay fixed relative to each other (the body moves rigidly over them) and move exactly
as the body's reported motion, >= 3 legs in stance, never two neighbours in the air, no joint
faster than the servos, and a gait switch mid-walk keeps every joint trajectory continuous."""
import math

import numpy as np
import pytest

from tigerbug_msgs.srv import SetGait

PERIOD = 1.0 / 50.0


def assert_reported_motion(motions):
    """What the stance feet did is exactly the body motion gait_state reports (vx, vy, wz)."""
    for _t, dx, dy, dyaw, v in motions:
        assert dx == pytest.approx(v[0] * PERIOD, abs=1e-6) and dy == pytest.approx(v[1] * PERIOD, abs=1e-6)
        assert dyaw == pytest.approx(v[2] * PERIOD, abs=1e-6)


def test_tripod_walks_in_x_y_yaw_and_turns_about_a_radius(gait_controller, gait_checks):
    node = gait_controller()
    segments = [('x', (0.1, 0.0, 0.0)), ('y', (0.0, 0.1, 0.0)), ('yaw', (0.0, 0.0, 0.5)),
                ('x+yaw', (0.08, 0.0, 0.3))]
    marks = []
    for name, cmd in segments:                 # one command after the other, mid-cycle
        t0 = node.drive(*cmd, seconds=2.5)
        marks.append((name, cmd, t0))
    node.drive(seconds=0.1)
    samples = [s for s in node.samples() if s.state in ('standing', 'walking')]
    walking = [s for s in samples if s.state == 'walking']
    assert len(walking) > 400, f'{len(walking)} walking cycles'
    motions = gait_checks.check_walk(samples, PERIOD)
    assert_reported_motion(motions)
    for s in walking:                            # tripod: only ever one tripod (or part) in the air
        air = set(np.flatnonzero(s.modes == 1) + 1)
        assert air <= {1, 3, 5} or air <= {2, 4, 6}, air
        assert s.gait == 'tripod' and s.pattern == 'tripod'
    # each segment's last second walks the commanded velocity, the tripods alternating
    for name, cmd, t1 in marks:
        seg = [s for s in walking if t1 - 1.0 <= s.t <= t1]
        seg_m = [m for m in motions if t1 - 1.0 <= m[0] <= t1]
        v = np.array([(d0, d1, dy) for _, d0, d1, dy, _ in seg_m]).mean(axis=0) / PERIOD
        np.testing.assert_allclose(v, cmd, atol=0.01, err_msg=name)
        groups = [tuple(np.flatnonzero(s.modes == 1) + 1) for s in seg if np.any(s.modes == 1)]
        assert (1, 3, 5) in groups and (2, 4, 6) in groups, name


@pytest.mark.parametrize('first,second', [('ripple', 'wave')])
def test_ripple_and_wave_and_switching_mid_walk(gait_controller, gait_checks, first, second):
    node = gait_controller(f'gait:={first}')
    cmd = (0.05, 0.02, 0.1)
    node.drive(*cmd, seconds=4.0)
    t_switch = node.drive(*cmd, seconds=0.05)
    res = node.call(SetGait, 'gait_controller/set_gait', gait=second)
    assert res.success, res.message
    t_end = node.drive(*cmd, seconds=5.0)
    bad = node.call(SetGait, 'gait_controller/set_gait', gait='gallop')
    assert not bad.success and 'unknown gait' in bad.message
    samples = [s for s in node.samples() if s.state in ('standing', 'walking')]
    # every joint trajectory is continuous across the switch (check_walk bounds every step)
    motions = gait_checks.check_walk(samples, PERIOD)
    assert_reported_motion(motions)
    walking = [s for s in samples if s.state == 'walking']
    before = [s for s in walking if t_switch - 2.0 <= s.t <= t_switch - 0.1]
    after = [s for s in walking if t_end - 3.0 <= s.t <= t_end]
    assert before and after
    assert all(s.gait == first and s.pattern == first for s in before)
    assert all(s.gait == second and s.pattern == second for s in after)
    # ripple: two legs in the air at a time, lifting 1, 3, 5, 2, 6, 4; wave: one, 1..6
    expect = {'ripple': (2, [1, 3, 5, 2, 6, 4], 2 / 3), 'wave': (1, [1, 2, 3, 4, 5, 6], 5 / 6)}
    for seg, name in ((before, first), (after, second)):
        most, order, beta = expect[name]
        assert max(np.count_nonzero(s.modes) for s in seg) == most, name
        lifts = gait_checks.lift_order(seg)
        assert len(lifts) >= 6, (name, lifts)
        i = lifts.index(order[0]) if order[0] in lifts[:6] else None
        seq = lifts[i:] if i is not None else lifts
        rot = order[order.index(seq[0]):] + order[:order.index(seq[0])]
        assert seq[:len(rot)] == rot[:len(seq)], (name, lifts)
        duty = np.mean([s.modes == 0 for s in seg], axis=0)       # Eq. 10, measured
        np.testing.assert_allclose(duty, beta, atol=0.12, err_msg=name)
    assert not any(math.isnan(s.margin) for s in samples)


def test_walks_with_the_body_posed(gait_controller, gait_checks):
    """5.2.1: walking with the body translated and rotated; the posture (body_pose) goes on top of
    the gait: seen from the neutral frame the stance feet are on the ground and rigid."""
    from dataclasses import replace

    from geometry_msgs.msg import PoseStamped

    from tigerbug.body import BodyPose, quaternion_from_rpy
    node = gait_controller()
    pose = BodyPose(0.01, -0.01, 0.015, 0.08, -0.05, 0.1)
    pub = node.probe.publisher(PoseStamped, 'body_pose')
    msg = PoseStamped()
    msg.header.frame_id = 'base_link'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = pose.x, pose.y, pose.z
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = quaternion_from_rpy(pose.roll, pose.pitch, pose.yaw)
    for _ in range(10):
        pub.publish(msg)
        node.probe.spin_for(0.05)
    t0 = node.drive(0.0, 0.0, 0.0, seconds=1.0)           # the posture is reached (rate limited)
    t1 = node.drive(0.08, 0.03, 0.1, seconds=3.0)
    samples = [s for s in node.samples() if t0 <= s.t <= t1 and s.state in ('standing', 'walking')]
    assert sum(s.state == 'walking' for s in samples) > 100
    neutral = [replace(s, feet=pose.feet_in_neutral(s.feet)) for s in samples]
    motions = gait_checks.check_walk(neutral, PERIOD)
    v = np.array([(d0, d1, dy) for t, d0, d1, dy, _ in motions if t >= t1 - 1.0]).mean(axis=0) / PERIOD
    np.testing.assert_allclose(v, (0.08, 0.03, 0.1), atol=0.01)
    # the body really is posed: in base_link the feet are not on a level plane 0.106 m below
    z = samples[-1].feet[:, 2]
    assert np.ptp(z[samples[-1].modes == 0]) > 0.01


def test_walks_with_the_thesis_differential_ik(gait_controller, gait_checks):
    """ik:=differential (Eq. 8 from the angles last commanded, re-homed every rehome_every
    cycles): the node walks the tripod with it; its stance feet (forward kinematics of the
    published angles) drift off the rigid motion of the closed form by microns a cycle, and a
    re-homing puts back what accumulated (a couple of millimetres), and the parameters are validated (a bad value is refused, the old one kept)."""
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.msg import ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters
    from rclpy.parameter import parameter_value_to_python
    node = gait_controller('ik:=differential', 'rehome_every:=25')
    node.drive(0.1, 0.0, 0.3, seconds=3.0)
    node.drive(seconds=0.1)
    walking = [s for s in node.samples() if s.state == 'walking']
    assert len(walking) > 100, f'{len(walking)} walking cycles'
    assert any(s.pattern == 'tripod' for s in walking)
    residuals = []
    for a, b in gait_checks.consecutive(walking, PERIOD):
        assert np.abs(b.q - a.q).max() <= gait_checks.SERVO_SPEED * PERIOD + 1e-9, 'a joint jumps'
        sw = b.modes == 1
        assert not np.any(sw & np.roll(sw, -1)) and np.count_nonzero(~sw) >= 3
        both = (a.modes == 0) & (b.modes == 0)
        if np.count_nonzero(both) >= 3:
            residuals.append(gait_checks.rigid_fit(a.feet[both], b.feet[both])[2])
    assert residuals and max(residuals) > 1e-7          # Eq. 8's error: not the closed form
    assert np.median(residuals) < 1e-4 and max(residuals) < 5e-3
    assert max(abs(s.feet[s.modes == 0, 2] - gait_checks.GROUND).max() for s in walking) < 5e-3

    def set_param(name, value):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value) if isinstance(value, str) \
            else ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=value)
        req = SetParameters.Request(parameters=[ParameterMsg(name=name, value=v)])
        return node.probe.call(SetParameters, 'gait_controller/set_parameters', req, timeout=20.0).results[0]

    bad = set_param('ik', 'jacobian')
    assert not bad.successful and 'ik' in bad.reason
    assert not set_param('rehome_every', -1).successful
    res = node.probe.call(GetParameters, 'gait_controller/get_parameters',
                          GetParameters.Request(names=['ik', 'rehome_every']), timeout=20.0)
    assert [parameter_value_to_python(v) for v in res.values] == ['differential', 25]
    assert set_param('ik', 'closed').successful
