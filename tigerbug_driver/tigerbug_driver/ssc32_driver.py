"""ssc32_driver: `joint_targets` (sensor_msgs/JointState) -> SSC-32 group moves over a serial port.

Topics (relative names):
  sub joint_targets          sensor_msgs/JointState, by name, any subset/order of the 18 joints
  pub joint_states           what the board was commanded (after clamping), once per processed target
  pub joint_states_readback  the board's own interpolated widths from QP at `readback_hz` (10 us
                             steps; NaN = servo off); not a measurement: RC servos report nothing
  pub diagnostics            port, baud, link state, VER string, achieved command rate, errors
Service:
  ~/relax (std_srvs/Trigger) power all servos down (#<ch>P0 for the 18 channels, one line)

The serial work (connect, VER check, back-off, group moves, read-back, reset detection) is in
tigerbug.ssc32.driver, in one thread; this node only wires it to ROS.
"""
from __future__ import annotations

import math
import sys

from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from rclpy.node import Node

from tigerbug.ros.diagnostics import ERROR, OK, WARN, Diagnostics, status
from tigerbug.ros.main import run_node
from tigerbug.ros.params import Param, ParameterError, ParameterSet
from tigerbug.ssc32.calibration import CalibrationError
from tigerbug.ssc32.driver import EXIT_ACTIONS, DriverConfig, Ssc32Driver

from .calibration_file import load_calibration

PARAMS = [
    Param('port', '/dev/ttyUSB0', 'serial device of the SSC-32', read_only=True),
    Param('baud', 115200, 'baud rate the SSC-32 is set to (8N1)', min=300, max=4_000_000,
          read_only=True),
    Param('calibration', '', 'calibration YAML (empty: the thesis Tables B1/B2 + Eq. B1 shipped in '
          'share/tigerbug_driver/config/calibration.yaml)', read_only=True),
    Param('move_time_ms', 20, 'T of each group move in ms (the controller period); 0 = no T',
          min=0, max=65535),
    Param('on_exit', 'hold', 'on shutdown: hold the last pose or relax (power the servos down)',
          choices=EXIT_ACTIONS),
    Param('readback_hz', 2.0, 'QP read-back rate (joint_states_readback, reset detection); 0 = off',
          min=0.0, max=50.0),
    Param('max_rate_hz', 0.0, 'cap on group moves per second; 0 = as fast as the line carries them',
          min=0.0, max=1000.0),
    Param('require_version', True, "refuse a port whose VER reply does not start with 'SSC32'",
          read_only=True),
    Param('write_timeout', 0.5, 'serial write timeout in s', min=0.01, max=10.0, read_only=True),
    Param('reconnect_max', 2.0, 'longest back-off between reconnect attempts in s', min=0.1,
          max=60.0, read_only=True),
    Param('diagnostics_period', 1.0, 'seconds between diagnostics messages', min=0.05, max=60.0,
          read_only=True),
]



class Ssc32DriverNode(Node):
    def __init__(self):
        super().__init__('ssc32_driver')
        # strict: a value the driver was given but cannot use stops it (exit 1), no fallback to a
        # default port or calibration that would drive some other servos
        self.params = ParameterSet(self, PARAMS, on_change=self._on_params, strict=True)
        prm = self.params
        self.calibration = load_calibration(prm.calibration, self.get_logger())
        self._states = self.create_publisher(JointState, 'joint_states', 10)
        self._readback = self.create_publisher(JointState, 'joint_states_readback', 10)
        config = DriverConfig(port=prm.port, baud=prm.baud, move_time_ms=prm.move_time_ms,
                              readback_hz=prm.readback_hz, max_rate_hz=prm.max_rate_hz,
                              require_version=prm.require_version, write_timeout_s=prm.write_timeout,
                              reconnect_max_s=prm.reconnect_max)
        self.driver = Ssc32Driver(self.calibration, config, on_command=self._publish_command,
                                  on_readback=self._publish_readback, on_event=self._log_event)
        self.create_subscription(JointState, 'joint_targets', self._on_targets, 10)
        self.create_service(Trigger, '~/relax', self._on_relax)
        self._diag = Diagnostics(self, self._report, period=prm.diagnostics_period)
        self._alive = True
        self.driver.start()
        self.get_logger().info(
            f'driving {len(self.calibration.names)} servos on {prm.port} at {prm.baud} baud '
            f'(calibration: {self.calibration.source}, T{prm.move_time_ms}, on_exit={prm.on_exit})')

    def _on_params(self, values: dict) -> str | None:
        try:
            self.driver.configure(move_time_ms=values['move_time_ms'],
                                  readback_hz=values['readback_hz'], max_rate_hz=values['max_rate_hz'])
        except ValueError as exc:
            return str(exc)
        return None

    # ---- ROS -> driver
    def _on_targets(self, msg: JointState) -> None:
        reason = self.driver.set_targets(list(msg.name), list(msg.position))
        if reason is not None:
            self.get_logger().warn(f'joint_targets rejected, nothing sent: {reason}',
                                   throttle_duration_sec=2.0)

    def _on_relax(self, request, response):
        ok, message = self.driver.relax()
        response.success = ok
        response.message = message
        if not ok:
            self.get_logger().error(f'relax: {message}')
        return response

    # ---- driver -> ROS (called from the serial thread; publish is thread-safe)
    def _joint_state(self, names, angles) -> JointState:
        msg = JointState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.name = list(names)
        msg.position = [float(a) for a in angles]
        return msg

    def _publish_command(self, names, angles) -> None:
        if self._alive:
            self._states.publish(self._joint_state(names, angles))

    def _publish_readback(self, names, angles) -> None:
        if self._alive:
            self._readback.publish(self._joint_state(names, angles))

    def _log_event(self, level: str, message: str) -> None:
        # one call site per severity: rclpy refuses a call site that changes its severity
        log = self.get_logger()
        if level == 'error':
            log.error(message)
        elif level == 'warn':
            log.warn(message)
        else:
            log.info(message)

    def _report(self):
        s = self.driver.status()
        hold = s['error_hold_s']
        if s['link'] != 'connected':
            level, text = ERROR, f"{s['link']}: {s['last_error'] or 'not connected'}"
        elif s['last_error_age_s'] < hold:
            level, text = ERROR, f"connected, recent error: {s['last_error']}"
        elif s['last_reset_age_s'] < 2 * hold:
            level, text = WARN, 'board reset detected (QP read 0 on a driven servo): pose re-sent'
        else:
            level, text = OK, f"connected to {s['version']}"
        values = {k: (f'{v:.3f}' if isinstance(v, float) and math.isfinite(v) else v)
                  for k, v in s.items() if k not in ('error_hold_s',)}
        for k in ('last_error_age_s', 'last_reset_age_s'):
            if not math.isfinite(s[k]):
                values[k] = 'never'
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


def main(args=None) -> int:
    try:
        return run_node(Ssc32DriverNode, args=args, on_shutdown=lambda node: node.shutdown())
    except CalibrationError as exc:
        print(f'ssc32_driver: calibration refused: {exc}', file=sys.stderr, flush=True)
        return 1
    except ParameterError as exc:
        print(f'ssc32_driver: parameter refused, nothing sent: {exc}', file=sys.stderr, flush=True)
        return 1


if __name__ == '__main__':
    sys.exit(main())
