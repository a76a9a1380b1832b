"""teleop_keyboard driven through a real pseudo-terminal, checked on real DDS.

Every test starts the installed executable in an 80x24 pty (see teleop_pty.py), types key bytes
into it and watches cmd_vel / body_pose_cmd / the gait services with the test's RosProbe.
"""
import math
import signal
import subprocess
import termios
import time

import pytest
from geometry_msgs.msg import Pose, Twist, TwistStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger
from tigerbug_msgs.msg import GaitState
from tigerbug_msgs.srv import SetGait

from tigerbug.ros.ament import find_executable

READY = r'service\s+none yet'
RAW_OFF = termios.ICANON | termios.ECHO | termios.ISIG


def is_stop(t: Twist) -> bool:
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z) == (0,) * 6


def started(node, probe, topic='cmd_vel'):
    """Wait until the node has drawn its screen and the probe sees its publisher."""
    node.wait_for_screen(READY)
    assert probe.wait_for(lambda: probe.node.count_publishers(topic) >= 1, 20), f'no {topic} publisher'


def hold(node, probe, key: bytes, until, timeout=20.0, every=0.2) -> bool:
    """Press ``key`` every ``every`` s (a held key's auto-repeat) until ``until()`` holds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        node.send(key)
        if probe.wait_for(until, every):
            return True
    return False


def test_walking_keys_repeat_and_stop_after_the_key_timeout(teleop, ros_probe):
    twists = ros_probe.subscribe(Twist, 'cmd_vel')
    node = teleop()
    started(node, ros_probe)
    screen = node.screen.text()
    for shown in ('u    i    o', 'm    ,    .', 'w/s forward/back', '1 tripod', 'q / Ctrl-C: quit',
                  'linear 0.050 m/s', 'angular 0.300 rad/s'):
        assert shown in screen
    assert node.lflag() & RAW_OFF == 0, 'terminal not in raw mode while running'

    # hold i: forward at the default 0.05 m/s
    assert hold(node, ros_probe, b'i', lambda: twists and twists[-1].linear.x > 0)
    node.wait_for_screen(r'command\s+x \+0\.050 y \+0\.000 m/s\s+yaw \+0\.000 rad/s\s+walking')
    # keep holding with keys 0.25 s apart (auto-repeat, slowed down): at repeat_rate = 10 Hz the
    # command goes out more often than keys arrive
    first = len(twists)
    keys = 0
    for _ in range(6):
        node.send(b'i')
        released = time.monotonic()
        keys += 1
        ros_probe.spin_for(0.25)
    during = twists[first:]
    assert len(during) > keys, f'{len(during)} commands for {keys} keys: not re-published'
    assert all((t.linear.x, t.linear.y, t.angular.z) == (0.05, 0.0, 0.0) for t in during)

    # release: a stop comes once no key arrived for key_timeout (0.8 s), and nothing after it
    assert ros_probe.wait_for(lambda: is_stop(twists[-1]), 10), 'no stop after the keys stopped'
    stopped_after = time.monotonic() - released
    assert stopped_after >= 0.75, f'stopped {stopped_after:.2f} s after the last key (< key_timeout)'
    n = len(twists)
    ros_probe.spin_for(1.5)
    assert len(twists) == n, 'published again after the stop: the robot would walk away'
    node.wait_for_screen(r'command\s+x \+0\.000 y \+0\.000 m/s\s+yaw \+0\.000 rad/s\s+stopped')

    # speed up 10 % (standing: nothing published), then walk sideways (holonomic J) and turn (u)
    node.send(b'+')
    node.wait_for_screen(r'linear 0\.055 m/s \(max 0\.100\)\s+angular 0\.330 rad/s')
    assert len(twists) == n
    assert hold(node, ros_probe, b'J', lambda: not is_stop(twists[-1]))
    assert (twists[-1].linear.x, twists[-1].linear.y, twists[-1].angular.z) == pytest.approx((0, 0.055, 0))
    assert hold(node, ros_probe, b'u', lambda: twists[-1].angular.z > 0)
    assert (twists[-1].linear.x, twists[-1].angular.z) == pytest.approx((0.055, 0.33))
    node.send(b' ')
    assert ros_probe.wait_for(lambda: is_stop(twists[-1]), 10), 'space did not stop'

    assert not node.screen.overflow, node.screen.overflow       # fits an 80x24 terminal
    node.send(b'q')
    assert node.wait() == 0


def test_posture_keys_publish_compounding_clamped_poses(teleop, ros_probe):
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    poses = ros_probe.subscribe(Pose, 'body_pose_cmd', latched)
    node = teleop('-p', 'posture_step_linear:=0.01', '-p', 'posture_step_angular:=0.1',
                  '-p', 'max_body_z:=0.025')
    node.wait_for_screen(READY)

    def last_is(x, y, z, qx, qy, qz, qw):
        if not poses:
            return False
        p = poses[-1]
        got = (p.position.x, p.position.y, p.position.z,
               p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w)
        return all(abs(a - b) < 1e-9 for a, b in zip(got, (x, y, z, qx, qy, qz, qw)))

    node.send(b'W')                                  # pitch 0.1 rad (nose down)
    assert ros_probe.wait_for(lambda: last_is(0, 0, 0, 0, math.sin(0.05), 0, math.cos(0.05)), 20), poses[-1:]
    node.send(b'w')                                  # 1 cm forward in the pitched body frame
    assert ros_probe.wait_for(lambda: last_is(0.01 * math.cos(0.1), 0, -0.01 * math.sin(0.1),
                                              0, math.sin(0.05), 0, math.cos(0.05)), 10), poses[-1]
    node.wait_for_screen(r'posture\s+x \+0\.010 y \+0\.000 z -0\.001 m\s+roll \+0\.000 pitch \+0\.100')
    node.send(b'n')                                  # back to neutral
    assert ros_probe.wait_for(lambda: last_is(0, 0, 0, 0, 0, 0, 1), 10), poses[-1]
    node.send(b'rrrr')                               # 4 cm up, clamped at max_body_z = 2.5 cm
    assert ros_probe.wait_for(lambda: last_is(0, 0, 0.025, 0, 0, 0, 1), 10), poses[-1]
    node.send(b'R')                                  # yaw left
    assert ros_probe.wait_for(lambda: last_is(0, 0, 0.025, 0, 0, math.sin(0.05), math.cos(0.05)), 10)
    node.wait_for_screen(r'posture\s+x \+0\.000 y \+0\.000 z \+0\.025 m\s+roll \+0\.000 pitch '
                         r'\+0\.000 yaw \+0\.100 rad')
    node.send(b'\x03')
    assert node.wait() == 0


def test_gait_keys_call_the_gait_services_and_show_the_result(teleop, ros_probe):
    calls = []

    def set_gait(request, response):
        calls.append(('set_gait', request.gait))
        response.success = request.gait != 'free'
        response.message = f'switched to {request.gait}' if response.success else 'not converged'
        return response

    def home(request, response):
        calls.append(('home',))
        response.success, response.message = True, 'legs at home'
        return response

    ros_probe.node.create_service(SetGait, 'gait_controller/set_gait', set_gait)
    ros_probe.node.create_service(Trigger, 'gait_controller/home', home)
    node = teleop()
    node.wait_for_screen(READY)

    node.send(b'2')
    assert ros_probe.wait_for(lambda: ('set_gait', 'ripple') in calls, 20), calls
    node.wait_for_screen(r'service\s+set_gait ripple: ok: switched to ripple')
    node.wait_for_screen(r'gait\s+ripple \(from set_gait\)')
    node.send(b'4')
    assert ros_probe.wait_for(lambda: ('set_gait', 'free') in calls, 20), calls
    node.wait_for_screen(r'service\s+set_gait free: REFUSED: not converged')
    node.wait_for_screen(r'gait\s+ripple')
    node.send(b'0')
    assert ros_probe.wait_for(lambda: ('home',) in calls, 20), calls
    node.wait_for_screen(r'service\s+home: ok: legs at home')
    assert calls == [('set_gait', 'ripple'), ('set_gait', 'free'), ('home',)]

    # what the gait controller reports wins over what was asked for
    state = ros_probe.publisher(GaitState, 'gait_state')
    deadline = time.monotonic() + 20
    while 'gait     wave (from gait_state)' not in node.screen.text() and time.monotonic() < deadline:
        state.publish(GaitState(gait='wave'))
        ros_probe.spin_for(0.2)
    node.wait_for_screen(r'gait\s+wave \(from gait_state\)', timeout=1)
    node.send(b'q')
    assert node.wait() == 0


def test_a_service_call_never_blocks_the_key_loop(teleop, ros_probe):
    node = teleop('-p', 'service_timeout:=3')           # an integer for a float parameter
    node.wait_for_screen(READY)
    node.send(b'3')                                      # no gait controller on this domain
    node.wait_for_screen(r'service\s+set_gait wave: calling gait_controller/set_gait')
    node.send(b'w')                                      # still served while the call waits
    node.wait_for_screen(r'posture\s+x \+0\.005')
    assert 'calling gait_controller/set_gait' in node.screen.text()
    node.wait_for_screen(r'service\s+set_gait wave: gait_controller/set_gait not available')

    # parameters change at run time, validated
    def set_param(name, value):
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return ros_probe.call(SetParameters, 'teleop_keyboard/set_parameters', request).results[0]

    assert set_param('linear_speed', 0.07).successful
    node.wait_for_screen(r'speed\s+linear 0\.070 m/s')
    refused = set_param('key_timeout', 0.01)
    assert not refused.successful and 'key_timeout' in refused.reason
    assert set_param('key_timeout', 2).successful       # an integer for a float parameter
    node.wait_for_screen(r'stop 2\.0 s after release')
    node.send(b'q')
    assert node.wait() == 0


@pytest.mark.parametrize('how', ['q', 'ctrl-c', 'sigterm', 'sigint'])
def test_every_exit_restores_the_terminal_and_sends_a_stop(teleop, ros_probe, how):
    twists = ros_probe.subscribe(Twist, 'cmd_vel')
    # a long key timeout: the final stop can only come from the exit path
    node = teleop('-p', 'key_timeout:=10.0')
    started(node, ros_probe)
    raw = termios.tcgetattr(node.slave)
    assert raw != node.initial and raw[3] & RAW_OFF == 0
    assert hold(node, ros_probe, b'i', lambda: twists and twists[-1].linear.x > 0)
    if how == 'q':
        node.send(b'q')
    elif how == 'ctrl-c':
        node.send(b'\x03')
    else:
        node.proc.send_signal(signal.SIGTERM if how == 'sigterm' else signal.SIGINT)
    assert node.wait() == 0, node.output[-2000:]
    assert termios.tcgetattr(node.slave) == node.initial, 'terminal settings not restored'
    assert ros_probe.wait_for(lambda: is_stop(twists[-1]), 10), 'no final stop'
    reason = {'q': "'q'", 'ctrl-c': 'Ctrl-C', 'sigterm': 'SIGTERM', 'sigint': 'SIGINT'}[how]
    assert f'quit ({reason}); sent a stop on cmd_vel' in node.output


def test_closing_the_terminal_stops_the_robot(teleop, ros_probe):
    twists = ros_probe.subscribe(Twist, 'cmd_vel')
    node = teleop('-p', 'key_timeout:=10.0')
    started(node, ros_probe)
    assert hold(node, ros_probe, b'i', lambda: twists and twists[-1].linear.x > 0)
    node.hang_up()                                   # the terminal window closes: SIGHUP, EIO
    assert node.wait() == 0
    assert ros_probe.wait_for(lambda: is_stop(twists[-1]), 10), 'no final stop after the hang-up'


def test_stamped_publishes_twist_stamped_in_base_link(teleop, ros_probe):
    twists = ros_probe.subscribe(TwistStamped, 'cmd_vel')
    # angular_speed: an integer for a float parameter; key_timeout: out of range -> the default
    node = teleop('-p', 'stamped:=true', '-p', 'angular_speed:=1', '-p', 'key_timeout:=99.0')
    started(node, ros_probe)
    assert 'cmd_vel (TwistStamped)' in node.screen.text()
    assert 'stop 0.8 s after release' in node.screen.text()
    assert hold(node, ros_probe, b'j', lambda: twists and twists[-1].twist.angular.z > 0)
    msg = twists[-1]
    assert msg.header.frame_id == 'base_link' and msg.header.stamp.sec > 0
    assert (msg.twist.linear.x, msg.twist.linear.y, msg.twist.angular.z) == (0.0, 0.0, 1.0)
    node.send(b'q')
    assert node.wait() == 0
    assert ros_probe.wait_for(lambda: twists[-1].twist.angular.z == 0.0, 10)


@pytest.mark.parametrize('stdin', ['devnull', 'pipe'])
def test_stdin_that_is_not_a_terminal_exits_at_once(ros_domain, stdin):
    exe = find_executable('tigerbug_teleop', 'teleop_keyboard')
    how = {'stdin': subprocess.DEVNULL} if stdin == 'devnull' else {'input': b'iiiiq'}
    done = subprocess.run([str(exe)], **how, capture_output=True, env=ros_domain.env(), timeout=30)
    assert done.returncode != 0
    assert b'standard input is not a terminal' in done.stderr, done.stderr
