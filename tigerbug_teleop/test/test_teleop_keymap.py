"""The ROS-free core of the keyboard teleop: key meanings, speeds, repeat/timeout, posture steps,
key decoding and the in-place screen (no rclpy, no terminal)."""
import math

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug_teleop.keymap import (GAIT_BINDINGS, HELP, MOVE_BINDINGS, POSTURE_BINDINGS, STOP,
                                    Teleop, TeleopConfig, clamp_pose)
from tigerbug_teleop.terminal import Screen, split_keys

from teleop_pty import ScreenModel


def test_walking_keys_follow_teleop_twist_keyboard():
    t = Teleop()
    expect = {'i': (0.05, 0, 0), ',': (-0.05, 0, 0), 'j': (0, 0, 0.3), 'l': (0, 0, -0.3),
              'u': (0.05, 0, 0.3), 'o': (0.05, 0, -0.3), 'm': (-0.05, 0, -0.3), '.': (-0.05, 0, 0.3),
              'J': (0, 0.05, 0), 'L': (0, -0.05, 0), 'I': (0.05, 0, 0), '<': (-0.05, 0, 0)}
    for key, (x, y, yaw) in expect.items():
        v = t.press(key, 0.0).velocity
        assert (v.x, v.y, v.yaw) == pytest.approx((x, y, yaw)), key


def test_holonomic_diagonals_keep_the_linear_speed():
    t = Teleop()
    for key, (sx, sy) in {'U': (1, 1), 'O': (1, -1), 'M': (-1, 1), '>': (-1, -1)}.items():
        v = t.press(key, 0.0).velocity
        assert math.hypot(v.x, v.y) == pytest.approx(0.05)
        assert (math.copysign(1, v.x), math.copysign(1, v.y), v.yaw) == (sx, sy, 0.0)


@pytest.mark.parametrize('key', ['k', 'K', ' ', '\r', 'unknown', 'x'])
def test_stop_keys_and_unknown_keys_stop(key):
    t = Teleop()
    t.press('i', 0.0)
    r = t.press(key, 0.1)
    assert r.velocity == STOP and not t.moving and t.poll(0.2) is None


@pytest.mark.parametrize('key', ['q', 'Q', '\x03', '\x04'])
def test_quit_keys_quit_with_a_stop(key):
    t = Teleop()
    t.press('i', 0.0)
    r = t.press(key, 0.1)
    assert r.quit and r.velocity == STOP


def test_speed_keys_scale_and_stop_at_the_maxima():
    t = Teleop(TeleopConfig(linear_speed=0.05, angular_speed=0.3, max_linear_speed=0.1,
                            max_angular_speed=0.5, speed_step=0.1))
    t.press('+', 0)
    assert (t.linear_speed, t.angular_speed) == pytest.approx((0.055, 0.33))
    t.press('[', 0)
    assert (t.linear_speed, t.angular_speed) == pytest.approx((0.0495, 0.33))
    t.press('}', 0)
    assert t.angular_speed == pytest.approx(0.363)
    for _ in range(50):
        t.press('+', 0)
    assert (t.linear_speed, t.angular_speed) == (0.1, 0.5)
    for _ in range(500):
        t.press('-', 0)
    assert t.linear_speed == pytest.approx(0.001) and t.angular_speed == pytest.approx(0.005)


def test_a_speed_key_while_walking_publishes_the_new_command_at_once():
    t = Teleop()
    t.press('i', 0.0)
    assert t.press(']', 0.1).velocity.x == pytest.approx(0.055)
    assert Teleop().press(']', 0.0).velocity is None          # standing: nothing to publish


def test_repeat_rate_and_key_timeout():
    t = Teleop(TeleopConfig(repeat_rate=10.0, key_timeout=0.8))
    assert t.press('i', 0.0).velocity.x == pytest.approx(0.05)
    assert t.press('i', 0.03).velocity is None        # the same key again: only refreshes the timer
    sent = []
    now = 0.0
    while now < 3.0:                                  # keys keep arriving every 0.3 s until t = 1.5
        if now <= 1.5 and round(now / 0.3, 6).is_integer():
            t.press('i', now)
        v = t.poll(now)
        if v is not None:
            sent.append((round(now, 2), v))
        now = round(now + 0.01, 2)
    moving = [s for s in sent if not s[1].is_zero]
    stops = [s for s in sent if s[1].is_zero]
    # re-published at 10 Hz from t = 0.1 until the timeout, then exactly one stop at 1.5 + 0.8
    assert [s[0] for s in moving] == pytest.approx([0.1 * k for k in range(1, 23)], abs=0.011)
    assert len(stops) == 1 and stops[0][0] == pytest.approx(2.3, abs=0.011)
    assert t.time_to_poll(3.0) is None and not t.moving


def test_time_to_poll_is_the_next_deadline():
    t = Teleop(TeleopConfig(repeat_rate=4.0, key_timeout=0.1))
    t.press('j', 10.0)
    assert t.time_to_poll(10.0) == pytest.approx(0.1)       # the timeout comes before the repeat
    t = Teleop(TeleopConfig(repeat_rate=20.0, key_timeout=1.0))
    t.press('j', 10.0)
    assert t.time_to_poll(10.01) == pytest.approx(0.04)


def test_default_key_timeout_outlasts_the_initial_key_repeat_delay():
    c = TeleopConfig()
    assert c.key_timeout > 0.6 and c.linear_speed == 0.05 and c.angular_speed == 0.3
    assert c.max_linear_speed >= 0.1


def test_posture_steps_compound_in_the_body_frame():
    c = TeleopConfig(posture_step_linear=0.01, posture_step_angular=0.1)
    t = Teleop(c)
    assert t.press('W', 0).pose == BodyPose(pitch=0.1)
    p = t.press('w', 0).pose
    # forward in the pitched body frame (5.2.1: changes are made w.r.t. the current posture)
    assert p == BodyPose(pitch=0.1).compose(BodyPose(x=0.01))
    assert (p.x, p.z) == pytest.approx((0.01 * math.cos(0.1), -0.01 * math.sin(0.1)))
    assert t.press('n', 0).pose == BodyPose()


def test_every_posture_key_moves_one_axis_by_one_step():
    c = TeleopConfig(posture_step_linear=0.004, posture_step_angular=0.05)
    names = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
    for key, (axis, sign) in POSTURE_BINDINGS.items():
        p = Teleop(c).press(key, 0).pose
        step = 0.004 if axis in ('x', 'y', 'z') else 0.05
        expected = [sign * step if n == axis else 0.0 for n in names]
        assert [getattr(p, n) for n in names] == pytest.approx(expected, abs=1e-12), key


def test_posture_is_clamped_to_the_limits():
    limits = BodyPose(0.01, 0.02, 0.015, 0.1, 0.1, 0.05)
    t = Teleop(TeleopConfig(posture_step_linear=0.004, posture_step_angular=0.04, posture_limits=limits))
    for key in 'rrrrrrrrAAAAAAAA':
        p = t.press(key, 0).pose
    assert p.z == pytest.approx(0.015) and p.roll == pytest.approx(-0.1)
    assert abs(p.y) <= 0.02 and abs(p.x) <= 0.01
    assert clamp_pose(BodyPose(1, -1, 1, -1, 1, -1), limits) == BodyPose(0.01, -0.02, 0.015, -0.1, 0.1, -0.05)


def test_compounding_agrees_with_rotation_matrices():
    rng = np.random.default_rng(3)
    keys = list(POSTURE_BINDINGS)
    c = TeleopConfig(posture_limits=BodyPose(1, 1, 1, 1, 1, 1))
    t = Teleop(c)
    transform = np.eye(4)
    for key in rng.choice(keys, 40):
        p = t.press(str(key), 0).pose
        axis, sign = POSTURE_BINDINGS[key]
        size = c.posture_step_linear if axis in ('x', 'y', 'z') else c.posture_step_angular
        d = BodyPose(**{axis: sign * size})
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = d.rotation, d.translation
        transform = transform @ step                  # body-frame moves multiply on the right
        assert p.rotation == pytest.approx(transform[:3, :3], abs=1e-9)
        assert p.translation == pytest.approx(transform[:3, 3], abs=1e-12)


def test_gait_and_home_keys():
    t = Teleop()
    assert {k: t.press(k, 0).gait for k in GAIT_BINDINGS} == {
        '1': 'tripod', '2': 'ripple', '3': 'wave', '4': 'free'}
    assert t.press('0', 0).home


def test_no_key_has_two_meanings():
    from tigerbug_teleop import keymap
    groups = [set(MOVE_BINDINGS), keymap.STOP_KEYS, keymap.QUIT_KEYS, set(keymap.SPEED_BINDINGS),
              set(POSTURE_BINDINGS), keymap.NEUTRAL_KEYS, set(GAIT_BINDINGS), keymap.HOME_KEYS]
    seen = set()
    for g in groups:
        assert not seen & g
        seen |= g


def test_split_keys():
    assert split_keys(b'ik q') == ['i', 'k', ' ', 'q']
    assert split_keys(b'\x1b[A\x1b[D\x1bOB\x1b[1;5C') == ['up', 'left', 'down', 'unknown']
    assert split_keys(b'\x1b') == ['unknown']
    assert split_keys('é'.encode() + b'i') == ['unknown', 'i']
    assert split_keys(b'\x03') == ['\x03']


def test_help_fits_80_columns():
    c = TeleopConfig()
    for line in HELP:
        assert len(line.format(timeout=c.key_timeout, up=1.1, down=0.9)) < 80


def test_screen_updates_only_changed_lines_in_place():
    out = []
    model = ScreenModel()
    screen = Screen(lambda s: (out.append(s), model.feed(s)), ['header one', 'header two'], status_row=4)
    screen.start()
    screen.update(['speed 1', 'posture 1'])
    out.clear()
    screen.update(['speed 1', 'posture 2'])
    assert out == ['\x1b[5;1Hposture 2\x1b[K']
    screen.update(['speed 1', 'posture 2'])
    assert len(out) == 1
    assert model.lines()[:5] == ['header one', 'header two', '', 'speed 1', 'posture 2']
    assert not model.overflow
