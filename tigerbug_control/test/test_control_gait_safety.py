"""gait_controller through real rclpy topics and services: cmd_vel timeout, NaN and out-of-range
cmd_vel (TwistStamped too), resting pose first, stand / sit / home, integer parameters, rejected
parameter sets, diagnostics."""
import math
import re

import numpy as np

import pytest
from geometry_msgs.msg import TwistStamped
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParametersAtomically
from std_srvs.srv import Trigger

from tigerbug.kinematics import inverse_kinematics
from tigerbug.workspace import resting_feet

PERIOD = 1.0 / 50.0


def test_cmd_vel_timeout_stops_the_walk_and_it_stands(gait_controller, gait_checks):
    node = gait_controller('cmd_vel_timeout:=0.3')
    t_last = node.drive(0.1, 0.0, 0.2, seconds=2.5)
    node.wait_state('standing', timeout=15.0)
    node.probe.spin_for(0.5)
    samples = [s for s in node.samples() if s.state in ('standing', 'walking')]
    gait_checks.check_walk(samples, PERIOD)
    after = [s for s in samples if s.t > t_last]
    assert after[0].state == 'walking' and after[-1].state == 'standing'
    # full speed until the timeout has passed, then it slows down; finally every foot is down
    slowing = next(s.t for s in after if s.v[0] < 0.1 - 1e-9)
    assert slowing - t_last >= 0.3 - 0.06, slowing - t_last      # not before the timeout
    assert slowing - t_last < 0.3 + 1.0, slowing - t_last        # (generous under CPU load)
    stood = next(s.t for s in after if s.state == 'standing')
    final = [s for s in after if s.t >= stood]
    assert all(np.all(s.modes == 0) for s in final)
    assert np.ptp(np.array([s.q for s in final]), axis=0).max() == 0.0   # nothing moves any more


def test_nan_cmd_vel_ignored_values_clamped_twist_stamped(gait_controller, gait_checks):
    node = gait_controller('cmd_vel_stamped:=true', 'max_linear_speed:=0.08', 'max_angular_speed:=0.3',
                           'cmd_vel_timeout:=0.5')
    pub = node.publisher(TwistStamped)

    def stamped(vx, vy, wz):
        m = TwistStamped()
        m.header.frame_id = 'base_link'
        m.header.stamp = node.probe.node.get_clock().now().to_msg()     # a zero stamp is refused
        m.twist.linear.x, m.twist.linear.y, m.twist.angular.z = vx, vy, wz
        return m

    t_valid = node.drive(5.0, 0.0, -4.0, seconds=2.5, pub=pub, make=stamped)   # clamped to the maxima
    node.drive(math.nan, 0.0, 0.0, seconds=0.6, pub=pub, make=stamped)
    node.drive(0.0, math.inf, 0.0, seconds=0.2, pub=pub, make=stamped)
    node.wait_state('standing', timeout=15.0)                     # NaN is no command: it times out
    samples = [s for s in node.samples() if s.state in ('standing', 'walking')]
    gait_checks.check_walk(samples, PERIOD)
    assert all(np.all(np.isfinite(s.q)) for s in samples)
    v = np.array([s.v for s in samples])
    assert np.hypot(v[:, 0], v[:, 1]).max() <= 0.08 + 1e-9 and np.abs(v[:, 2]).max() <= 0.3 + 1e-9
    steady = [s for s in samples if t_valid - 0.6 <= s.t <= t_valid]
    assert steady and all(s.v[0] == pytest.approx(0.08) and s.v[2] == pytest.approx(-0.3) for s in steady)
    # the NaN messages change nothing: the last valid command holds until its 0.5 s timeout
    # (which cannot end before 0.5 s after that command was published)
    during = [s for s in samples if t_valid < s.t <= t_valid + 0.45]
    assert during and all(s.v[0] == pytest.approx(0.08) and s.v[2] == pytest.approx(-0.3) for s in during)
    node.proc.wait_for_output(r'non-finite', timeout=10.0)


def test_resting_first_stand_home_sit_services(gait_controller, gait_checks):
    node = gait_controller('stand_on_start:=false', stand=False)
    node.wait_state('resting', timeout=60.0)
    node.drive(0.1, 0.0, 0.0, seconds=1.0)               # resting: cmd_vel does not move it
    rest = inverse_kinematics(resting_feet(0.04)).angles
    first = node.samples()
    assert first and all(s.state == 'resting' for s in first)
    np.testing.assert_allclose(first[0].q, rest, atol=1e-9)      # the first pose ever sent
    assert np.ptp(np.array([s.q for s in first]), axis=0).max() == 0.0
    res = node.call(Trigger, 'gait_controller/stand')
    assert res.success
    node.wait_state('standing', timeout=20.0)
    node.drive(0.0, -0.08, 0.2, seconds=2.0)
    res = node.call(Trigger, 'gait_controller/home')
    assert res.success, res.message
    node.wait_state('homing', timeout=10.0)
    node.wait_state('standing', timeout=20.0)
    node.probe.spin_for(0.2)
    homed = node.samples()[-1]
    np.testing.assert_allclose(homed.q, np.zeros((6, 3)), atol=1e-9)   # every servo at its centre
    res = node.call(Trigger, 'gait_controller/sit')
    assert res.success
    node.wait_state('resting', timeout=20.0)
    node.probe.spin_for(0.2)
    samples = node.samples()
    np.testing.assert_allclose(samples[-1].q, rest, atol=1e-9)
    states = [s.state for s in samples]
    order = [x for i, x in enumerate(states) if i == 0 or x != states[i - 1]]
    assert order == ['resting', 'rising', 'standing', 'walking', 'standing', 'homing', 'standing',
                     'sitting', 'resting'], order
    for a, b in gait_checks.consecutive(samples, PERIOD):      # smooth all the way
        assert np.abs(b.q - a.q).max() <= gait_checks.SERVO_SPEED * PERIOD + 1e-9
    res = node.call(Trigger, 'gait_controller/home')
    assert not res.success and 'stand first' in res.message


def _set(node, **values):
    """Set parameters at once (one result: all or none)."""
    req = SetParametersAtomically.Request()
    for name, value in values.items():
        v = ParameterValue()
        if isinstance(value, float):
            v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
        elif isinstance(value, bool):
            v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
        elif isinstance(value, int):
            v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
        else:
            v.type, v.string_value = ParameterType.PARAMETER_STRING, value
        req.parameters.append(ParameterMsg(name=name, value=v))
    return node.probe.call(SetParametersAtomically, 'gait_controller/set_parameters_atomically', req,
                           timeout=20.0).result


def test_integer_rate_parameters_validated_diagnostics(gait_controller, gait_checks):
    from diagnostic_msgs.msg import DiagnosticArray  # noqa: F401
    node = gait_controller('rate_hz:=20')                  # an integer where a float is declared
    node.drive(0.05, 0.0, 0.0, seconds=2.0)
    samples = node.samples()
    periods = np.diff([s.t for s in samples])
    assert 0.04 < np.median(periods) < 0.07            # 20 Hz, not 50 (generous: the machine is shared)
    gait_checks.check_walk([s for s in samples if s.state in ('standing', 'walking')], 0.05)
    # an invalid combination is refused with the reason, the old values stay
    r = _set(node, standing_height=0.14, stride_length=0.1)
    assert not r.successful and 'workspace' in r.reason, r.reason
    r = _set(node, foot_height='high')
    assert not r.successful and 'number' in r.reason
    r = _set(node, gait='gallop')
    assert not r.successful and 'unknown gait' in r.reason
    r = _set(node, min_swing_time=2.0, max_swing_time=1.0)
    assert not r.successful and 'min_swing_time' in r.reason
    r = _set(node, stride_length=0.5)
    assert not r.successful and 'out of range' in r.reason
    # a valid change takes effect on the next cycles: lower swings, another rate (integer again).
    # A swing already in the air when the change arrives finishes at its old height (no jump), so
    # look only after the longest swing (max_swing_time 0.8 s = 40 cycles at 50 Hz) has landed,
    # counted in published cycles, not wall-clock time (a loaded machine runs the timer late).
    r = _set(node, foot_height=0.015, rate_hz=50)
    assert r.successful, r.reason
    n0 = len(node.samples())
    while len(node.samples()) - n0 < 60:
        node.drive(0.05, 0.0, 0.0, seconds=0.2)
    t0 = node.samples()[-1].t
    t1 = node.drive(0.05, 0.0, 0.0, seconds=2.5)
    later = [s for s in node.samples() if t0 <= s.t <= t1]
    assert 0.015 < np.median(np.diff([s.t for s in later])) < 0.03      # 50 Hz now
    assert max(s.feet[:, 2].max() for s in later) <= gait_checks.GROUND + 0.015 + 1e-6
    assert max(s.feet[:, 2].max() for s in later) > gait_checks.GROUND + 0.01
    gait_checks.check_walk([s for s in later if s.state in ('standing', 'walking')], PERIOD)
    # diagnostics: the node's own timer statistics
    diags = node.probe.received['diagnostics']
    assert node.probe.wait_for(lambda: any(st.name == 'gait_controller' for d in diags for st in d.status), 10)
    status = [st for d in diags for st in d.status if st.name == 'gait_controller'][-1]
    keys = {kv.key: kv.value for kv in status.values}
    assert {'period_mean_ms', 'jitter_p99_ms', 'cycles', 'state'} <= set(keys)
    assert keys['rate_hz'] == '50' and keys['gait'] == 'tripod'
    assert float(keys['period_mean_ms']) > 0.0 and float(keys['jitter_p99_ms']) >= 0.0


def test_invalid_start_parameters_fall_back_to_the_defaults(gait_controller):
    from rcl_interfaces.srv import GetParameters
    node = gait_controller('standing_height:=0.14', 'stride_length:=0.1', 'ratehz:=20', 'free_rules:=default',
                           stand=False)
    node.proc.wait_for_output(r'parameters rejected .*workspace.*; using the defaults', timeout=30.0)
    # a name the node does not have (a typo) is said, not silently dropped
    node.proc.wait_for_output(r"parameter 'ratehz' was given but gait_controller has no such parameter: "
                              r"ignored; did you mean 'rate_hz'\?", timeout=10.0)
    node.wait_state('standing', timeout=30.0)
    # ... and only such a name: the parameters it has (given in the same breath) are not called unknown
    assert not re.search(r"'(standing_height|stride_length|free_rules)' was given but", node.proc.output), \
        node.proc.output
    req = GetParameters.Request(names=['standing_height', 'stride_length'])
    values = node.probe.call(GetParameters, 'gait_controller/get_parameters', req, timeout=20.0).values
    assert [v.double_value for v in values] == [pytest.approx(0.106), pytest.approx(0.05)]
    assert node.samples()[-1].feet[:, 2] == pytest.approx(-0.106)
