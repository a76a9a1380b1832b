"""gait_controller with the restrictedness free gait, through real rclpy topics and services:
``gait:=free`` walks and settles into the tripod (gait_state.pattern), gait_state.restrictedness
is each leg's total R of the published pose (Eq. 13), the smoothing parameter changes it at run
time, and ``set_gait`` switches free <-> fixed gaits mid-walk without resetting the legs. The
feet are read back from joint_targets by forward kinematics (Eq. A2)."""
import time

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters

from tigerbug.restrictedness import Restrictedness
from tigerbug_msgs.srv import SetGait

PERIOD = 1.0 / 50.0
FAST = ('max_linear_speed:=0.25',)            # 0.2 m/s at 50 Hz: 4 mm per cycle


def check_free_walk(samples, checks):
    """What every cycle of any gait must satisfy; the free gait's held stance feet (4.5.2) may
    slide, so stance feet are not required to move rigidly."""
    ground = checks.GROUND
    for s in samples:
        on = s.feet[:, 2] <= ground + checks.AIR
        assert np.all(s.feet[:, 2] >= ground - checks.AIR)
        assert np.all(s.modes[~on] == 1), (s.t, s.modes, s.feet[:, 2])
        sw = s.modes == 1
        assert not np.any(sw & np.roll(sw, -1)), f'neighbours in swing at {s.t}: {s.modes}'
        assert np.count_nonzero(~sw) >= 3
    for a, b in checks.consecutive(samples, PERIOD):
        assert np.abs(b.q - a.q).max() <= checks.SERVO_SPEED * PERIOD + 1e-9, 'a joint jumps'


def drive_until(node, cmd, predicate, timeout):
    """Publish ``cmd`` until ``predicate(last gait_state)`` holds (or ``timeout`` s)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        node.drive(*cmd, seconds=0.5)
        if node.states and predicate(node.states[-1]):
            return True
    return False


def set_param(node, name, value: float):
    req = SetParameters.Request()
    v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    req.parameters.append(ParameterMsg(name=name, value=v))
    res = node.probe.call(SetParameters, 'gait_controller/set_parameters', req, timeout=20.0)
    return res.results[0]


def test_free_gait_converges_to_tripod_and_reports_restrictedness(gait_controller, gait_checks):
    node = gait_controller('gait:=free', *FAST)
    st = node.states[-1]
    assert st.gait == 'free' and st.state == 'standing'
    np.testing.assert_allclose(list(st.restrictedness), 0.4, atol=1e-6)     # 4 x 0.1 at home
    ok = drive_until(node, (0.2, 0.0, 0.0), lambda s: s.pattern == 'tripod', timeout=40.0)
    assert ok, f'no tripod; last pattern {node.states[-1].pattern!r}:\n{node.proc.output}'
    t_conv = node.drive(0.2, 0.0, 0.0, seconds=1.5)
    last = node.states[-1]
    assert last.gait == 'free' and last.pattern == 'tripod'
    assert 0 < last.converged_cycle <= last.cycle
    samples = [s for s in node.samples() if s.state in ('standing', 'walking')]
    check_free_walk(samples, gait_checks)
    walking = [s for s in samples if s.state == 'walking']
    # once the pattern is reported, only ever (part of) one tripod is in the air
    settled = [s for s in walking if s.pattern == 'tripod']
    assert len(settled) > 40
    for s in settled:
        air = set(np.flatnonzero(s.modes == 1) + 1)
        assert air <= {1, 3, 5} or air <= {2, 4, 6}, air
    # gait_state.restrictedness is Eq. 13 of the published feet: the joint angles of the pose
    # and the distance to the neighbour each foot moved towards (its motion since the last cycle)
    by_stamp = {m.header.stamp.sec + m.header.stamp.nanosec * 1e-9: m for m in list(node.states)}
    model = Restrictedness()
    checked = 0
    for a, b in gait_checks.consecutive(walking, PERIOD):
        r = model.of_feet(b.feet, b.feet - a.feet).total
        np.testing.assert_allclose(list(by_stamp[b.t].restrictedness), r, atol=1e-6)
        checked += 1
    assert checked > 100
    # the body moves forward at about the commanded speed once settled (held feet aside)
    seg = [s for s in walking if t_conv - 1.0 <= s.t <= t_conv]
    vx = np.mean([s.v[0] for s in seg])
    assert vx == pytest.approx(0.2, abs=0.03)


def test_smoothing_and_max_restrictedness_are_parameters(gait_controller):
    node = gait_controller('gait:=free')
    assert set_param(node, 'smoothing', 0.4).successful
    ok = node.probe.wait_for(lambda: np.allclose(list(node.states[-1].restrictedness), 1.6, atol=1e-6), 10.0)
    assert ok, list(node.states[-1].restrictedness)                       # 4 x 0.4 standing
    assert not set_param(node, 'smoothing', 1.5).successful                  # outside (0, 1)
    assert set_param(node, 'smoothing', 0.1).successful
    assert set_param(node, 'max_restrictedness', 0.75).successful
    assert set_param(node, 'swing_distance', 0.05).successful
    ok = drive_until(node, (0.1, 0.0, 0.0), lambda s: s.pattern == 'tripod', timeout=40.0)
    assert ok, node.states[-1].pattern
    assert max(max(s.restrictedness) for s in list(node.states)[-200:]) > 0.6


def test_set_gait_switches_free_and_fixed_both_ways_without_reset(gait_controller, gait_checks):
    node = gait_controller('gait:=tripod', *FAST)
    cmd = (0.15, 0.05, 0.0)
    node.drive(*cmd, seconds=2.0)
    t1 = node.drive(*cmd, seconds=0.05)
    res = node.call(SetGait, 'gait_controller/set_gait', gait='free')
    assert res.success, res.message
    ok = drive_until(node, cmd, lambda s: s.gait == 'free' and s.pattern == 'tripod', timeout=40.0)
    assert ok, node.states[-1].pattern
    t2 = node.drive(*cmd, seconds=0.05)
    res = node.call(SetGait, 'gait_controller/set_gait', gait='ripple')
    assert res.success, res.message
    node.drive(*cmd, seconds=3.0)
    t3 = node.drive(*cmd, seconds=0.05)
    res = node.call(SetGait, 'gait_controller/set_gait', gait='free')
    assert res.success, res.message
    t4 = node.drive(*cmd, seconds=3.0)
    samples = [s for s in node.samples() if s.state in ('standing', 'walking')]
    check_free_walk(samples, gait_checks)           # every joint continuous across the switches
    gaits = [s.gait for s in samples if s.state == 'walking']
    order = [g for i, g in enumerate(gaits) if i == 0 or g != gaits[i - 1]]
    assert order == ['tripod', 'free', 'ripple', 'free'], order
    # no reset: at each switch the legs are where the old gait left them (not at home), and
    # the first cycles of the new gait continue from there
    home = samples[0].feet
    for t in (t1, t2, t3):
        around = [s for s in samples if t - 0.1 <= s.t <= t + 0.3]
        assert around
        assert max(np.abs(s.feet - home).max() for s in around) > 0.01
    after = [s for s in samples if t3 < s.t <= t4 and s.gait == 'free']
    assert after and any(s.modes.any() for s in after)


def get_params(node, names):
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    req = GetParameters.Request(names=list(names))
    res = node.probe.call(GetParameters, 'gait_controller/get_parameters', req, timeout=20.0)
    return {n: parameter_value_to_python(v) for n, v in zip(names, res.values)}


def test_free_rules_preset_and_rule_parameters(gait_controller):
    """free_rules:=thesis sets every free.* rule to the thesis' reading, a rule given with -p wins
    over the preset, a bad value is refused, and free_rules at run time resets them all."""
    node = gait_controller('gait:=free', 'free_rules:=thesis', 'free.stagger:=true', stand=False)
    names = ['free.near_band', 'free.yield_to_restricted', 'free.stagger', 'free.priority',
             'free.landing_clamp', 'free.move_while_relieved', 'free.wait_unsupported']
    got = get_params(node, names)
    assert got == {'free.near_band': 0.0, 'free.yield_to_restricted': False, 'free.stagger': True,
                   'free.priority': 'lru', 'free.landing_clamp': False,
                   'free.move_while_relieved': False, 'free.wait_unsupported': False}
    req = SetParameters.Request()
    req.parameters.append(ParameterMsg(name='free.priority', value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value='random')))
    res = node.probe.call(SetParameters, 'gait_controller/set_parameters', req, timeout=20.0)
    assert not res.results[0].successful and 'priority' in res.results[0].reason
    req = SetParameters.Request()
    req.parameters.append(ParameterMsg(name='free_rules', value=ParameterValue(
        type=ParameterType.PARAMETER_STRING, string_value='default')))
    res = node.probe.call(SetParameters, 'gait_controller/set_parameters', req, timeout=20.0)
    assert res.results[0].successful
    end = time.monotonic() + 20.0
    while time.monotonic() < end:
        got = get_params(node, names)
        if got['free.near_band'] == 0.15:
            break
        time.sleep(0.1)
    assert got == {'free.near_band': 0.15, 'free.yield_to_restricted': True, 'free.stagger': True,
                   'free.priority': 'lru', 'free.landing_clamp': True,
                   'free.move_while_relieved': True, 'free.wait_unsupported': True}
