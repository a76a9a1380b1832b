"""ssc32_driver: `joint_targets` (sensor_msgs/JointState) -> SSC-32 group moves over a serial port.

Topics (relative names):
  sub joint_targets          sensor_msgs/JointState, by name, any subset/order of the 18 joints
  pub joint_states           what the board was commanded (after clamping), once per processed target;
                             transient local (the newest kept): a restarted controller starts there
  pub joint_states_readback  the board's own interpolated widths from QP at `readback_hz` (10 us
                             steps; NaN = servo off); not a measurement: RC servos report nothing
  pub diagnostics            port, baud, link and power state, VER string, command rate, errors;
                             WARN while targets are being clamped, ERROR while publishers compete
  pub servo_power            std_msgs/String, latched (transient local, depth 1): disconnected |
                             relaxed | powered, on every change (the gait controller rests while
                             the servos are relaxed and does not stand while disconnected)
Services:
  ~/relax  (std_srvs/Trigger) sit the robot down, then power all servos down (#<ch>P0, one line);
                             they stay relaxed, whatever targets arrive, until ~/enable
  ~/enable (std_srvs/Trigger) power the servos again: the newest target is the first move

Safety: every move is capped at max_joint_speed by the group's T (the driver models the board's
interpolation), whatever the publisher sends; the first move after power-up or enable has no
known start and goes without T (the board ignores T then). More than one publisher streaming
into joint_targets (two controllers): nothing new is sent until one remains (ERROR diagnostics).

The serial work (connect, VER check, back-off, group moves, read-back, reset detection) is in
tigerbug.ssc32.driver, in one thread; this node only wires it to ROS.
"""
from __future__ import annotations

import math
import sys
import threading
from dataclasses import dataclass

import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger

from tigerbug.config import from_values, parameter
from tigerbug.ros.diagnostics import ERROR, OK, WARN, Diagnostics, status
from tigerbug.ros.main import Refusal, run_node
from tigerbug.ros.subscriptions import subscribe_with_info
from tigerbug.ros.wire import JointStateWire
from tigerbug.ros.params import ParameterError, ParameterSet, params_of
from tigerbug.ssc32.calibration import CalibrationError
from tigerbug.ssc32.driver import EXIT_ACTIONS, DriverConfig, SourceMonitor, Ssc32Driver
from tigerbug.throttle import ReasonThrottle

from .calibration_file import load_calibration


@dataclass(frozen=True)
class Ssc32DriverNodeParams:
    """ssc32_driver's own parameters (the driver's settings are DriverConfig's)."""

    calibration: str = parameter('', 'calibration YAML (empty: the thesis Tables B1/B2 + Eq. B1 shipped in '
        'share/tigerbug_driver/config/calibration.yaml)', read_only=True)
    on_exit: str = parameter('hold', 'on shutdown: hold the last pose, or relax (sit down, then power the '
        'servos down)', choices=EXIT_ACTIONS)
    diagnostics_period: float = parameter(
        1.0, 'seconds between diagnostics messages', min=0.05, max=60.0, read_only=True)


PARAMS = [
    *params_of(DriverConfig),
    *params_of(Ssc32DriverNodeParams),
]



class Ssc32DriverNode(Node):
    def __init__(self, **options):
        # options: rclpy's Node options (a composed process gives each node its own cli_args)
        super().__init__('ssc32_driver', **options)
        # strict: a value the driver was given but cannot use stops it (exit 1), no fallback to a
        # default port or calibration that would drive some other servos
        self.params = ParameterSet(self, PARAMS, on_change=self._on_params, strict=True)
        prm = self.params
        self.calibration = load_calibration(prm.calibration, self.get_logger())
        # latched (transient local, the newest kept): a restarted controller starts from this pose
        self._states = self.create_publisher(JointState, 'joint_states', QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._readback = self.create_publisher(JointState, 'joint_states_readback', 10)
        self._command_wire, self._readback_wire = JointStateWire(), JointStateWire()
        config = from_values(DriverConfig, prm.as_dict())
        self.driver = Ssc32Driver(self.calibration, config, on_command=self._publish_command,
                                  on_readback=self._publish_readback, on_event=self._log_event)
        self._throttle = ReasonThrottle(2.0)
        self._sources = SourceMonitor(window=1.0)
        self._rivals = 1
        self._held_rival = 0
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._power_pub = self.create_publisher(String, 'servo_power', latched)
        self._power_sent = None
        # with each message's sequence number (rival publishers: _on_targets)
        subscribe_with_info(self, JointState, 'joint_targets', self._on_targets, 10)
        self.create_service(Trigger, '~/relax', self._on_relax)
        self.create_service(Trigger, '~/enable', self._on_enable)
        self._diag = Diagnostics(self, self._report, period=prm.diagnostics_period)
        self._alive = True
        # servo_power follows the serial thread's events (connect, link lost, relaxed) and the
        # services at once; the timer is only a safety net
        self._power_lock = threading.Lock()
        self.create_timer(1.0, self._publish_power)
        self.driver.start()
        self._publish_power()
        self.get_logger().info(
            f'driving {len(self.calibration.names)} servos on {prm.port} at {prm.baud} baud '
            f'(calibration: {self.calibration.source}, T{prm.move_time_ms}, on_exit={prm.on_exit})')

    def _on_params(self, values: dict) -> str | None:
        try:
            self.driver.configure(move_time_ms=values['move_time_ms'],
                                  readback_hz=values['readback_hz'], max_rate_hz=values['max_rate_hz'],
                                  max_joint_speed=values['max_joint_speed'])
        except ValueError as exc:
            return str(exc)
        return None

    # ---- ROS -> driver
    def _warn(self, text: str) -> None:
        """A warning, throttled per kind of message (2 s each), with the count it suppressed."""
        suppressed = self._throttle.allow(text, time.monotonic())
        if suppressed is not None:
            self.get_logger().warn(text + (f' ({suppressed} more like it in the last 2 s)' if suppressed else ''))

    def _on_targets(self, msg: JointState, info: dict | None) -> None:
        now = time.monotonic()
        seq = info.get('publication_sequence_number') if isinstance(info, dict) else None
        rivals = self._sources.feed(seq, now)
        if rivals > 1:
            if self._rivals <= 1:
                self.get_logger().error(
                    f'{rivals} publishers are streaming into joint_targets (a second controller?): '
                    'holding the pose, nothing new is sent until one remains')
            self._rivals = rivals
            self._held_rival += 1
            return
        if self._rivals > 1:
            self.get_logger().info('one publisher on joint_targets again: following it (speed-capped)')
            self._rivals = 1
        reason = self.driver.set_targets(msg.name, msg.position)      # it copies what it keeps
        if reason is not None:
            self._warn(f'joint_targets rejected, nothing sent: {reason}')
        elif self.driver.last_clamped:
            self._warn('joint_targets clamped to the joint limits: ' + ', '.join(self.driver.last_clamped))

    def _on_relax(self, request, response):
        ok, message = self.driver.relax()
        response.success = ok
        response.message = message
        if not ok:
            self.get_logger().error(f'relax: {message}')
        self._publish_power()
        return response

    def _on_enable(self, request, response):
        response.success, response.message = self.driver.enable()
        if not response.success:
            self.get_logger().error(f'enable: {response.message}')
        self._publish_power()
        return response

    def _publish_power(self) -> None:
        """Publish servo_power if it changed (from the executor's and the serial thread)."""
        with self._power_lock:
            state = self.driver.power_state
            if state != self._power_sent and self._alive:
                self._power_pub.publish(String(data=state))
                self._power_sent = state
                self.get_logger().info(f'servo power: {state}')

    # ---- driver -> ROS (called from the serial thread; publish is thread-safe; each wire is
    # used by one thread only)
    def _publish_command(self, names, angles) -> None:
        if self._alive:
            self._states.publish(self._command_wire.serialized(self.get_clock().now().to_msg(), names, angles))

    def _publish_readback(self, names, angles) -> None:
        if self._alive:
            self._readback.publish(self._readback_wire.serialized(self.get_clock().now().to_msg(), names,
                                                                  angles))

    def _log_event(self, level: str, message: str) -> None:
        # one call site per severity: rclpy refuses a call site that changes its severity
        log = self.get_logger()
        if level == 'error':
            log.error(message)
        elif level == 'warn':
            log.warn(message)
        else:
            log.info(message)
        self._publish_power()                        # a connect, a lost link, a relax: power changed

    def _report(self):
        s = self.driver.status()
        hold = s['error_hold_s']
        rivals = self._sources.active(time.monotonic())
        if s['link'] != 'connected':
            level, text = ERROR, f"{s['link']}: {s['last_error'] or 'not connected'}"
        elif rivals > 1:
            level, text = ERROR, f'{rivals} publishers on joint_targets: holding, nothing new sent'
        elif s['last_error_age_s'] < hold:
            level, text = ERROR, f"connected, recent error: {s['last_error']}"
        elif s['last_reset_age_s'] < 2 * hold:
            level, text = WARN, 'board reset detected (QP read 0 on a driven servo): pose re-sent'
        elif s['last_clamp_age_s'] < 2.0:
            level, text = WARN, f"targets clamped to the joint limits: {s['last_clamp']}"
        elif s['power'] == 'relaxed':
            level, text = OK, f"connected to {s['version']}; servos relaxed (~/enable powers them)"
        else:
            level, text = OK, f"connected to {s['version']}"
        values = {k: (f'{v:.3f}' if isinstance(v, float) and math.isfinite(v) else v)
                  for k, v in s.items() if k not in ('error_hold_s',)}
        for k in ('last_error_age_s', 'last_reset_age_s', 'last_clamp_age_s'):
            if not math.isfinite(s[k]):
                values[k] = 'never'
        values['joint_targets_publishers'] = rivals
        values['held_rival_messages'] = self._held_rival
        return status(f'{self.get_name()}: SSC-32 link', level, text,
                      hardware_id=f"ssc32@{s['port']}", **values)

    # ---- shutdown (run_node's on_shutdown; the rclpy context may be gone, the port is not)
    def shutdown(self) -> None:
        self._alive = False
        action = self.params.on_exit
        # the rclpy context may already be shut down: log the last events to stderr
        self.driver.on_event = lambda level, message: print(
            f'[{level.upper()}] [ssc32_driver]: {message}', file=sys.stderr, flush=True)
        self.driver.stop(action)
        print(f'ssc32_driver: stopped (on_exit={action})', file=sys.stderr, flush=True)


#: what the node refuses to start with (run_node's ``refused``): a line on stderr and exit status 1
REFUSALS: list[Refusal] = [(CalibrationError, 'calibration refused'),
                           (ParameterError, 'parameter refused, nothing sent')]


def main(args=None) -> int:
    return run_node(Ssc32DriverNode, args=args, on_shutdown=lambda node: node.shutdown(),
                    refused=REFUSALS, program='ssc32_driver')


if __name__ == '__main__':
    sys.exit(main())
