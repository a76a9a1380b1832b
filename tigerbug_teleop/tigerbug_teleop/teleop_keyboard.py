"""teleop_keyboard: drive TigerBug from a terminal.

Walking keys -> geometry_msgs/Twist (or TwistStamped) on `cmd_vel`, posture keys ->
geometry_msgs/Pose on `body_pose_cmd`, gait keys -> `gait_controller/set_gait` and
`gait_controller/home`. What the keys mean lives in ``keymap`` (no ROS), the terminal handling in
``terminal`` (no ROS); this module is the thin node and the key loop.

Threads: rclpy spins in a background thread (subscriptions, service responses, parameter
changes); the main thread owns the terminal: it waits in select() for a key, a signal or a wake-up
from the ROS thread, with a timeout that is the next repeat/key-timeout deadline.
"""
from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from std_srvs.srv import Trigger
from tigerbug_msgs.msg import GaitState
from tigerbug_msgs.srv import SetGait

from tigerbug.config import parameter
from tigerbug.body import BodyPose
from tigerbug.ros.frames import FRAME_PREFIX, frame
from tigerbug.ros.params import ParameterSet, params_of

from .keymap import HELP, STOP, Reaction, Teleop, TeleopConfig, Velocity
from .output import TeleopOutput
from .terminal import RawTerminal, Screen, split_keys

NODE_NAME = 'teleop_keyboard'
NOT_A_TERMINAL = (
    f'{NODE_NAME}: standard input is not a terminal. This node reads single key presses, so run '
    'it in an interactive terminal of its own (not from a launch file, a pipe or /dev/null).')
WIDTH = 79                      # status lines fit an 80-column terminal without wrapping


@dataclass(frozen=True)
class TeleopKeyboardParams:
    """teleop_keyboard's parameters (ROS parameters of the same names)."""

    cmd_vel_stamped: bool = parameter(False, 'publish geometry_msgs/TwistStamped on cmd_vel instead of Twist (the '
        'name gait_controller takes it under)', read_only=True)
    stamped: bool = parameter(
        False, 'old name of cmd_vel_stamped (still works; either one true = stamped)', read_only=True)
    frame_id: str = parameter('base_link', 'header.frame_id of TwistStamped (under frame_prefix)', read_only=True)
    linear_speed: float = parameter(0.05, 'initial walking speed (m/s)', min=0.0, max=1.0)
    angular_speed: float = parameter(0.3, 'initial turning speed (rad/s)', min=0.0, max=5.0)
    max_linear_speed: float = parameter(0.1, 'the speed keys stop here (m/s)', min=0.001, max=1.0)
    max_angular_speed: float = parameter(1.0, 'the speed keys stop here (rad/s)', min=0.001, max=5.0)
    speed_step: float = parameter(0.1, 'fraction a speed key changes a speed by', min=0.01, max=0.5)
    repeat_rate: float = parameter(
        10.0, 're-publish the walking command at this rate while a key is held (Hz)', min=1.0, max=100.0)
    key_timeout: float = parameter(0.8, 'stop when no walking key arrived for this long (s); longer than the '
        "terminal's initial key-repeat delay", min=0.05, max=10.0)
    posture_step_linear: float = parameter(0.005, 'body translation per posture key (m)', min=0.0001, max=0.05)
    posture_step_angular: float = parameter(0.02, 'body rotation per posture key (rad)', min=0.001, max=0.5)
    max_body_x: float = parameter(0.03, 'body translation limit along x (m)', min=0.0, max=0.2)
    max_body_y: float = parameter(0.03, 'body translation limit along y (m)', min=0.0, max=0.2)
    max_body_z: float = parameter(0.03, 'body translation limit along z (m)', min=0.0, max=0.2)
    max_body_roll: float = parameter(0.2, 'body rotation limit about x (rad)', min=0.0, max=1.0)
    max_body_pitch: float = parameter(0.2, 'body rotation limit about y (rad)', min=0.0, max=1.0)
    max_body_yaw: float = parameter(0.2, 'body rotation limit about z (rad)', min=0.0, max=1.0)
    service_timeout: float = parameter(5.0, 'how long a gait service call may take to find the service and '
        'answer (s)', min=0.1, max=60.0)


PARAMS = [
    *params_of(TeleopKeyboardParams),
    FRAME_PREFIX,
]


def config_from(values: dict) -> TeleopConfig:
    return TeleopConfig(
        linear_speed=values['linear_speed'], angular_speed=values['angular_speed'],
        max_linear_speed=values['max_linear_speed'], max_angular_speed=values['max_angular_speed'],
        speed_step=values['speed_step'], repeat_rate=values['repeat_rate'],
        key_timeout=values['key_timeout'], posture_step_linear=values['posture_step_linear'],
        posture_step_angular=values['posture_step_angular'],
        posture_limits=BodyPose(values['max_body_x'], values['max_body_y'], values['max_body_z'],
                                values['max_body_roll'], values['max_body_pitch'],
                                values['max_body_yaw']))


class TeleopKeyboard(Node):
    def __init__(self, wake=lambda: None):
        super().__init__(NODE_NAME)
        self._wake = wake                   # tells the key loop to redraw
        self.lock = threading.Lock()        # guards self.teleop (key loop vs parameter changes)
        self.params = ParameterSet(self, PARAMS, on_change=self._reconfigure)
        self.teleop = Teleop(config_from(self.params.as_dict()))
        self.header_changed = False
        self.gait = 'unknown'
        self.gait_source = ''
        self.result = 'none yet'
        self._workers: list[threading.Thread] = []
        self._closing = threading.Event()
        self.stamped = bool(self.params.cmd_vel_stamped or self.params.stamped)
        if self.params.stamped:
            self.get_logger().warn('parameter stamped is the old name of cmd_vel_stamped (the name '
                                   'gait_controller uses): it still works')
        self.output = TeleopOutput(self, self.stamped,
                                   lambda: frame(self.params.frame_prefix, self.params.frame_id))
        self._set_gait = self.create_client(SetGait, 'gait_controller/set_gait')
        self._home = self.create_client(Trigger, 'gait_controller/home')
        self.create_subscription(GaitState, 'gait_state', self._on_gait_state, qos_profile_sensor_data)

    # -- parameters -----------------------------------------------------------------------------
    def _reconfigure(self, values: dict) -> str | None:
        try:
            config = config_from(values)
        except ValueError as exc:
            return str(exc)
        with self.lock:
            self.teleop.reconfigure(config)
        self.header_changed = True
        self._wake()
        return None

    # -- keys -----------------------------------------------------------------------------------
    def handle_key(self, key: str) -> Reaction:
        with self.lock:
            reaction = self.teleop.press(key, time.monotonic())
        if reaction.velocity is not None:
            self.publish_velocity(reaction.velocity)
        if reaction.pose is not None:
            self.publish_pose(reaction.pose)
        if reaction.gait is not None:
            self._call(self._set_gait, SetGait.Request(gait=reaction.gait), f'set_gait {reaction.gait}')
        if reaction.home:
            self._call(self._home, Trigger.Request(), 'home')
        return reaction

    def tick(self) -> float | None:
        """Publish what the repeat timer says is due; seconds until the next deadline."""
        with self.lock:
            now = time.monotonic()
            due = self.teleop.poll(now)
            wait = self.teleop.time_to_poll(now)
        if due is not None:
            self.publish_velocity(due)
        return wait

    # -- output ---------------------------------------------------------------------------------
    def publish_velocity(self, v: Velocity) -> None:
        self.output.publish_velocity(v)

    def publish_pose(self, p: BodyPose) -> None:
        self.output.publish_pose(p)

    def send_stop(self, timeout: float = 1.0) -> None:
        """The final stop: publish it and wait (briefly) until subscribers have it."""
        with self.lock:
            self.teleop.press('k', time.monotonic())
        self.publish_velocity(STOP)
        self.output.cmd_vel.wait_for_all_acked(Duration(seconds=timeout))

    # -- services (never block the key loop) ----------------------------------------------------
    def _call(self, client, request, label: str) -> None:
        self._set_result(f'{label}: calling {client.srv_name} ...')
        worker = threading.Thread(target=self._call_worker, args=(client, request, label), daemon=True)
        self._workers = [w for w in self._workers if w.is_alive()] + [worker]
        worker.start()

    def _call_worker(self, client, request, label: str) -> None:
        timeout = self.params.service_timeout
        deadline = time.monotonic() + timeout
        try:
            while not client.service_is_ready():
                if self._closing.wait(0.05):
                    return
                if time.monotonic() > deadline:
                    self._set_result(f'{label}: {client.srv_name} not available')
                    return
            done = threading.Event()
            future = client.call_async(request)
            future.add_done_callback(lambda _: done.set())
            while not done.wait(0.05):
                if self._closing.is_set():
                    return
                if time.monotonic() > deadline:
                    self._set_result(f'{label}: no answer within {timeout:g} s')
                    return
            response = future.result()
        except Exception as exc:  # noqa: BLE001 - shown on screen, the key loop goes on
            self._set_result(f'{label}: failed: {exc}')
            return
        verdict = 'ok' if response.success else 'REFUSED'
        self._set_result(f'{label}: {verdict}' + (f': {response.message}' if response.message else ''))
        if label.startswith('set_gait') and response.success and self.gait_source != 'gait_state':
            self.gait, self.gait_source = request.gait, 'set_gait'
            self._wake()

    def close(self) -> None:
        """End pending service calls (their threads must not outlive the node)."""
        self._closing.set()
        for worker in self._workers:
            worker.join(2.0)

    def _set_result(self, text: str) -> None:
        self.result = text
        self._wake()

    def _on_gait_state(self, msg: GaitState) -> None:
        if msg.gait != self.gait or self.gait_source != 'gait_state':
            self.gait, self.gait_source = msg.gait, 'gait_state'
            self._wake()

    # -- the screen -----------------------------------------------------------------------------
    def header(self) -> list[str]:
        c = self.teleop.config
        kind = 'TwistStamped' if self.stamped else 'Twist'
        lines = [f'TigerBug {NODE_NAME}: cmd_vel ({kind}), body_pose_cmd (Pose)']
        lines += [line.format(timeout=c.key_timeout, up=1 + c.speed_step, down=1 - c.speed_step)
                  for line in HELP]
        return [line[:WIDTH] for line in lines + ['-' * WIDTH]]

    def status_lines(self) -> list[str]:
        with self.lock:
            t = self.teleop
            c, v, p, moving = t.config, t.velocity, t.posture, t.moving
            lin, ang = t.linear_speed, t.angular_speed
        src = f' (from {self.gait_source})' if self.gait_source else ''
        lines = [
            f'speed    linear {lin:.3f} m/s (max {c.max_linear_speed:.3f})   '
            f'angular {ang:.3f} rad/s (max {c.max_angular_speed:.3f})',
            f'command  x {_signed(v.x)} y {_signed(v.y)} m/s  yaw {_signed(v.yaw)} rad/s  '
            + ('walking' if moving else 'stopped'),
            f'posture  x {_signed(p.x)} y {_signed(p.y)} z {_signed(p.z)} m  roll {_signed(p.roll)} '
            f'pitch {_signed(p.pitch)} yaw {_signed(p.yaw)} rad',
            f'gait     {self.gait}{src}',
            f'service  {self.result}',
        ]
        # text from other nodes (service messages, gait names) must not move the cursor
        return [''.join(ch if ch.isprintable() else '?' for ch in line[:WIDTH]) for line in lines]


def _signed(value: float) -> str:
    text = f'{value:+.3f}'
    return '+0.000' if text == '-0.000' else text


class _Wakeup:
    """A self-pipe: signal handlers and the ROS thread wake the key loop's select()."""

    def __init__(self):
        self.r, self.w = os.pipe()
        os.set_blocking(self.r, False)
        os.set_blocking(self.w, False)

    def __call__(self) -> None:
        try:
            os.write(self.w, b'.')
        except (BlockingIOError, OSError):
            pass                                # already pending (or closing): fine

    def drain(self) -> None:
        try:
            while os.read(self.r, 256):
                pass
        except (BlockingIOError, OSError):
            pass

    def close(self) -> None:
        os.close(self.r)
        os.close(self.w)


def _writer(fd: int):
    def write(text: str) -> None:
        data = text.encode()
        try:
            while data:
                data = data[os.write(fd, data):]
        except OSError:                         # the terminal went away: nothing to show it on
            pass
    return write


def key_loop(node: TeleopKeyboard, term: RawTerminal, screen: Screen, wake: _Wakeup,
             quit_reason: list[str]) -> str:
    """Keys -> node until a quit key, a signal or the terminal closing; returns the reason."""
    while True:
        wait = node.tick()
        if quit_reason:
            return quit_reason[0]
        if node.header_changed:
            node.header_changed = False
            screen.start(node.header())
        screen.update(node.status_lines())
        ready, _, _ = select.select([term.fd, wake.r], [], [], 0.5 if wait is None else min(wait, 0.5))
        if wake.r in ready:
            wake.drain()
        if term.fd in ready:
            data = term.read()
            if not data:
                return 'the terminal closed'
            for key in split_keys(data):
                if node.handle_key(key).quit:
                    return 'Ctrl-C' if key == '\x03' else repr(key)


def main(args=None) -> int:
    stdin = sys.stdin.fileno() if sys.stdin is not None else 0
    if not os.isatty(stdin):
        print(NOT_A_TERMINAL, file=sys.stderr)
        return 2
    # Our own handlers: in raw mode Ctrl-C is a key, and SIGINT/SIGTERM/SIGHUP must end the key
    # loop (final stop, terminal restored) rather than rclpy's context.
    rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
    wake = _Wakeup()
    quit_reason: list[str] = []

    def on_signal(signum, _frame):
        quit_reason.append(signal.Signals(signum).name)
        wake()

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})    # blocked by `tigerbug up`
    node = executor = spinner = None
    status, reason = 0, ''
    try:
        node = TeleopKeyboard(wake=wake)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name='rclpy-spin', daemon=True)
        spinner.start()
        write = _writer(sys.stdout.fileno())
        with RawTerminal(stdin) as term:
            header = node.header()
            screen = Screen(write, header, status_row=len(header) + 1)
            try:
                screen.start()
                reason = key_loop(node, term, screen, wake, quit_reason)
            finally:
                try:
                    node.send_stop()
                finally:
                    screen.update(node.status_lines())
                    screen.finish()
        # the terminal is back in its own mode from here on (and may be gone: a hang-up)
        write(f'{NODE_NAME}: quit ({reason}); sent a stop on cmd_vel\n')
    except Exception:  # noqa: BLE001 - reported after the terminal is restored
        status = 1
        try:
            traceback.print_exc()
        except OSError:
            pass
    finally:
        if node is not None:
            node.close()
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if spinner is not None:
            spinner.join(2.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        wake.close()
    return status


if __name__ == '__main__':
    sys.exit(main())
