"""The joystick teleop's core (joymap, no ROS): the shipped mappings load and are distinct; no
motion, posture or service unless the deadman is held; its release sends exactly one stop; the
sticks scale to the maxima; posture mode places the body; the gait button cycles the gaits;
a quiet joystick stops the robot once; malformed mappings are refused with the reason."""
from pathlib import Path

import pytest

from tigerbug_teleop.joymap import JoyConfig, JoyMapping, JoyTeleop
from tigerbug_teleop.keymap import Velocity

CONFIG = Path(__file__).resolve().parent.parent / 'config'


def load(name):
    return JoyMapping.load(CONFIG / f'joy_{name}.yaml')


def joy(m, axes=None, buttons=()):
    a = [0.0] * 8
    for key, value in (axes or {}).items():
        a[m.axes[key].axis] = value
    b = [0] * 13
    for key in buttons:
        b[m.buttons[key]] = 1
    return a, b


@pytest.mark.parametrize('name', ['xbox', 'f710', 'ps4'])
def test_shipped_mappings(name):
    m = load(name)
    assert m.name == name and m.buttons['deadman'] >= 0
    used = [i for k, i in m.buttons.items() if i >= 0]
    assert len(used) == len(set(used)), f'{name}: two functions on one button'
    assert all(m.axes[k].axis >= 0 for k in ('linear_x', 'linear_y', 'angular_z'))


def test_deadman_motion_release_and_services():
    m = load('xbox')
    t = JoyTeleop(m, JoyConfig(max_linear_speed=0.1, max_angular_speed=0.5))
    # stick pushed without the deadman: nothing; buttons refused
    r = t.update(*joy(m, {'linear_x': 1.0}, ['stand']), 0.0)
    assert r.velocity is None and not r.services and r.refused == ['stand']
    # held: full stick = the maxima; diagonal clamped to the maximum speed
    r = t.update(*joy(m, {'linear_x': 1.0, 'angular_z': -0.5}, ['deadman']), 0.1)
    assert r.velocity == Velocity(0.1, 0.0, -0.25)
    r = t.update(*joy(m, {'linear_x': 1.0, 'linear_y': 1.0}, ['deadman']), 0.2)
    assert abs(r.velocity.x ** 2 + r.velocity.y ** 2 - 0.01) < 1e-12
    # the repeat timer re-sends while held and moving
    assert t.poll(0.25) is None and t.poll(0.31) == r.velocity
    # release with the stick still pushed: exactly one stop, then silence
    r = t.update(*joy(m, {'linear_x': 1.0}), 0.35)
    assert r.velocity == Velocity()
    assert t.update(*joy(m, {'linear_x': 1.0}), 0.4).velocity is None
    assert t.poll(1.0) is None
    # held again, buttons act on their press (edge), once
    assert t.update(*joy(m, {}, ['deadman', 'stand']), 0.5).services == ['stand']
    assert t.update(*joy(m, {}, ['deadman', 'stand']), 0.55).services == []
    assert t.update(*joy(m, {}, ['deadman', 'gait']), 0.6).services == ['set_gait ripple']
    t.update(*joy(m, {}, ['deadman']), 0.65)
    assert t.update(*joy(m, {}, ['deadman', 'gait']), 0.7).services == ['set_gait wave']
    assert t.update(*joy(m, {}, ['deadman', 'sit', 'home']), 0.8).services == ['sit', 'home']


def test_posture_mode_deadzone_turbo_and_a_quiet_joystick():
    m = load('ps4')
    t = JoyTeleop(m, JoyConfig(max_linear_speed=0.1, deadzone=0.1, turbo_factor=2.0, joy_timeout=0.5))
    # posture held: the sticks place the body, no walking
    r = t.update(*joy(m, {'body_x': 0.5, 'body_roll': -1.0}, ['deadman', 'posture']), 0.0)
    assert r.velocity is None
    assert r.pose.x == pytest.approx(0.015) and r.pose.roll == pytest.approx(0.2)
    assert t.update(*joy(m, {}, ['deadman', 'neutral']), 0.1).pose.x == 0.0
    # within the deadzone: still
    assert t.update(*joy(m, {'linear_x': 0.08}, ['deadman']), 0.2).velocity is None
    r = t.update(*joy(m, {'linear_x': 0.5}, ['deadman', 'turbo']), 0.3)
    assert r.velocity.x == pytest.approx(0.1)
    # the joy node went quiet (unplugged) while walking: one stop
    assert t.poll(0.85) == Velocity() and t.poll(0.9) is None


@pytest.mark.parametrize('data, reason', [
    ({'buttons': {}}, 'deadman is required'),
    ({'buttons': {'deadman': 4, 'jump': 1}}, 'unknown names'),
    ({'axes': {'linear_x': {'axis': 'one'}}, 'buttons': {'deadman': 0}}, 'must be an index'),
    ({'axes': {'linear_x': {'axis': 1, 'gain': 2}}, 'buttons': {'deadman': 0}}, 'axis: N, scale: S'),
    ([1, 2], 'not a YAML mapping')])
def test_malformed_mappings_refused(data, reason):
    with pytest.raises(ValueError, match=reason):
        JoyMapping.from_dict(data, 'bad')
