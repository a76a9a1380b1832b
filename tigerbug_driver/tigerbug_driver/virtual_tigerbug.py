"""virtual_tigerbug: a virtual TigerBug behind an SSC-32 emulator on a pseudo-terminal.

The SSC-32 emulator (tigerbug.ssc32.emulator) creates a pty and a symlink to it at `port_link`, so
the real `ssc32_driver` connects to it unchanged (`-p port:=<port_link>`). Every `1/rate_hz` s the
emulator's current (interpolated) pulse widths are turned back into joint angles with the same
calibration the driver uses, and the body motion core (tigerbug.sim.VirtualBody) moves the body so
that the feet on the ground stay put. Until the board has received its first pose (every channel
off) the body lies on the ground; the diagnostics say so.

Topics (relative names):
  pub ground_truth/odom  nav_msgs/Odometry: frame `odom` (gravity-aligned, z up, origin on the
                   ground under the start position) -> child `base_link`; pose, and twist in
                   base_link. The simulation's exact pose (covariances 0); the robot's own estimate,
                   the leg odometry, is gait_controller's `odom`.
  pub imu          (sensor-data QoS: best effort) sensor_msgs/Imu at `imu_rate_hz`, frame base_link: orientation = the body's
                   attitude w.r.t. gravity (slope included; roll/pitch with Gaussian noise of
                   `imu_noise_stddev` rad: the inclinometer; yaw is the simulation's heading),
                   angular_velocity from the pose change, linear_acceleration the quasi-static
                   specific force R^T (0, 0, g); covariances diag(stddev^2) (a floor of 1e-8)
  pub diagnostics  body (stability margin, contacts, falls, slip, lying/standing) and link (pty,
                   symlink, bytes received)
A fall (the support the legs gave had a negative stability margin while a leg was lifted; the body
tipped over) is logged as an error and counted in the diagnostics, never hidden.
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu

from tigerbug.body import quaternion_from_rpy, rotation_rpy, rpy_from_rotation
from tigerbug.ros.diagnostics import ERROR, OK, WARN, Diagnostics, status
from tigerbug.ros.frames import FRAME_PREFIX, frame
from tigerbug.ros.main import run_node
from tigerbug.ros.params import Param, ParameterSet
from tigerbug.sim import Ground, VirtualBody
from tigerbug.sim.contact import ContactTolerances
from tigerbug.ssc32.calibration import CalibrationError
from tigerbug.ssc32.emulator import Ssc32Emulator

from .calibration_file import load_calibration

PACKAGE = 'tigerbug_driver'
G = 9.80665

PARAMS = [
    Param('port_link', '/tmp/tigerbug_ssc32', 'path of the symlink to the emulator pseudo-terminal '
          '(give it to ssc32_driver as `port`)', read_only=True),
    Param('baud', 115200, 'baud rate the emulated SSC-32 is set to', min=300, max=4_000_000,
          read_only=True),
    Param('calibration', '', 'calibration YAML, same format as ssc32_driver (empty: the shipped '
          'share/tigerbug_driver/config/calibration.yaml)', read_only=True),
    Param('slope_roll', 0.0, 'gradient of the virtual ground about x, rad (a change re-seats the body)',
          min=-0.6, max=0.6),
    Param('slope_pitch', 0.0, 'gradient of the virtual ground about y, rad (a change re-seats the body)',
          min=-0.6, max=0.6),
    Param('rate_hz', 50.0, 'simulation steps per second', min=1.0, max=1000.0, read_only=True),
    Param('imu_rate_hz', 50.0, 'inclinometer (imu) messages per second', min=0.1, max=1000.0,
          read_only=True),
    Param('imu_noise_stddev', 0.002, 'inclinometer noise on roll and pitch, rad (1 sigma)', min=0.0,
          max=0.5),
    Param('seed', 0, 'random seed of the inclinometer noise (0: from the clock)', min=0),
    Param('contact_tolerance', 0.001, 'm a foot may be above the ground and still touch it; lift, '
          'slip and fall tolerances scale with it (the SSC-32 1 us steps move a foot ~0.8 mm)',
          min=1e-5, max=0.02, read_only=True),
    Param('belly_height', 0.03, 'm from base_link down to the body plate the robot lies on',
          min=0.0, max=0.2, read_only=True),
    Param('odom_frame', 'odom', 'frame id of odom', read_only=True),
    Param('base_frame', 'base_link', 'child frame id of odom, frame id of imu', read_only=True),
    FRAME_PREFIX,
    Param('diagnostics_period', 1.0, 'seconds between diagnostics messages', min=0.05, max=60.0,
          read_only=True),
]



class VirtualTigerBug(Node):
    def __init__(self):
        super().__init__('virtual_tigerbug')
        self.params = ParameterSet(self, PARAMS, on_change=self._on_params)
        prm = self.params
        self.calibration = load_calibration(prm.calibration, self.get_logger())
        self.body = VirtualBody(ground=Ground(prm.slope_roll, prm.slope_pitch),
                                tolerances=ContactTolerances.scaled(prm.contact_tolerance),
                                belly_height=prm.belly_height)
        self.state = self.body.state
        self._rng = np.random.default_rng(prm.seed or None)
        self._odom = self.create_publisher(Odometry, 'ground_truth/odom', 10)
        self._imu = self.create_publisher(Imu, 'imu', qos_profile_sensor_data)   # REP-2003
        self.emulator = Ssc32Emulator(link_path=prm.port_link, baud=prm.baud)
        self.emulator.start()
        self._first_pose_at: float | None = None
        self._last_fall: tuple[float, float] | None = None       # (sim time, margin)
        self._logged_falls = 0
        self._last_t = time.monotonic()
        self._steps = 0
        self.create_timer(1.0 / prm.rate_hz, self._step)
        self.create_timer(1.0 / prm.imu_rate_hz, self._publish_imu)
        self._diag = Diagnostics(self, self._report, period=prm.diagnostics_period)
        self.get_logger().info(
            f'virtual TigerBug: SSC-32 emulator on {self.emulator.port} -> '
            f'{Path(prm.port_link).resolve() if Path(prm.port_link).exists() else "?"} at {prm.baud} '
            f'baud (calibration: {self.calibration.source}); ground slope roll {prm.slope_roll:.4f} '
            f'pitch {prm.slope_pitch:.4f} rad; {prm.rate_hz:g} Hz; the body lies on the ground until '
            f'the board receives a pose')

    def _on_params(self, values: dict) -> str | None:
        if (values['slope_roll'], values['slope_pitch']) != (self.params.slope_roll, self.params.slope_pitch):
            x, y, z = self.body.state.position
            _, _, yaw = rpy_from_rotation(self.body.state.rotation)
            self.body.ground = Ground(values['slope_roll'], values['slope_pitch'])
            self.body.reset(float(x), float(y), yaw)
            self.get_logger().info(f"ground slope now roll {values['slope_roll']:.4f} pitch "
                                   f"{values['slope_pitch']:.4f} rad; body re-seated")
        return None

    # ---- simulation ----
    def _step(self) -> None:
        now = time.monotonic()
        dt, self._last_t = now - self._last_t, now
        try:
            angles = self.calibration.angles_from_widths(self.emulator.pulse_widths())
            state = self.body.step(angles, max(dt, 1e-4))
        except Exception as exc:  # noqa: BLE001 - a bad step must not kill the robot
            self.get_logger().error(f'simulation step failed: {exc}', throttle_duration_sec=2.0)
            return
        self._steps += 1
        if self._first_pose_at is None and state.powered.any():
            self._first_pose_at = state.time
            self.get_logger().info('first pose received: the legs carry the body'
                                   if state.contacts.any() else 'first pose received')
        if state.fell:
            if state.falls > self._logged_falls:             # one log line per fall event
                self._logged_falls = state.falls
                self.get_logger().error(
                    f'FALL #{state.falls}: stability margin {state.margin * 1000:.1f} mm with legs '
                    f'{[k + 1 for k in np.flatnonzero(~state.contacts)]} off the ground; the body tipped over')
            self._last_fall = (state.time, state.margin)
        self.state = state
        self._publish_odom(state)

    def _publish_odom(self, s) -> None:
        prm = self.params
        msg = Odometry()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame(prm.frame_prefix, prm.odom_frame)
        msg.child_frame_id = frame(prm.frame_prefix, prm.base_frame)
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = (float(v) for v in s.position)
        qx, qy, qz, qw = quaternion_from_rpy(*rpy_from_rotation(s.rotation))
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = qx, qy, qz, qw
        v = s.rotation.T @ s.linear_velocity                # twist in the child frame
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = (float(x) for x in v)
        w = s.angular_velocity
        msg.twist.twist.angular.x, msg.twist.twist.angular.y, msg.twist.twist.angular.z = (float(x) for x in w)
        self._odom.publish(msg)

    def _publish_imu(self) -> None:
        s = self.state
        sd = self.params.imu_noise_stddev
        roll, pitch, yaw = rpy_from_rotation(s.rotation)
        if sd > 0:
            roll += float(self._rng.normal(0.0, sd))
            pitch += float(self._rng.normal(0.0, sd))
        msg = Imu()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame(self.params.frame_prefix, self.params.base_frame)
        qx, qy, qz, qw = quaternion_from_rpy(roll, pitch, yaw)
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = qx, qy, qz, qw
        var = max(sd * sd, 1e-8)
        msg.orientation_covariance = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var]
        w = s.angular_velocity
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (float(x) for x in w)
        msg.angular_velocity_covariance = [1e-4, 0.0, 0.0, 0.0, 1e-4, 0.0, 0.0, 0.0, 1e-4]
        # quasi-static: the accelerometer reads the reaction to gravity, in the (noisy) body frame
        f = rotation_rpy(roll, pitch, yaw).T @ np.array([0.0, 0.0, G])
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (float(x) for x in f)
        msg.linear_acceleration_covariance = [1e-2, 0.0, 0.0, 0.0, 1e-2, 0.0, 0.0, 0.0, 1e-2]
        self._imu.publish(msg)

    # ---- diagnostics ----
    def _report(self):
        s = self.state
        prm = self.params
        roll, pitch, yaw = rpy_from_rotation(s.rotation)
        values = dict(
            stability_margin_m=f'{s.margin:.4f}' if math.isfinite(s.margin) else 'n/a',
            contacts=''.join('1' if c else '0' for c in s.contacts),
            powered_legs=''.join('1' if c else '0' for c in s.powered),
            falls=s.falls,
            last_fall_time_s=f'{self._last_fall[0]:.2f}' if self._last_fall else 'none',
            last_fall_margin_m=f'{self._last_fall[1]:.4f}' if self._last_fall else 'none',
            slip_total_m=' '.join(f'{v:.4f}' for v in s.slip_total),
            slipping_legs=''.join('1' if c else '0' for c in s.slip > 0),
            attitude_roll_deg=f'{math.degrees(roll):.2f}', attitude_pitch_deg=f'{math.degrees(pitch):.2f}',
            x_m=f'{s.position[0]:.4f}', y_m=f'{s.position[1]:.4f}', z_m=f'{s.position[2]:.4f}',
            yaw_rad=f'{yaw:.4f}', slope_roll=prm.slope_roll, slope_pitch=prm.slope_pitch,
            sim_time_s=f'{s.time:.2f}', steps=self._steps)
        if s.falls and s.fell:
            body = status('virtual_tigerbug: body', ERROR,
                          f'falling: stability margin {s.margin * 1000:.1f} mm ({s.falls} falls)', **values)
        elif not s.powered.any():
            body = status('virtual_tigerbug: body', WARN,
                          'lying on the ground: the board has not received a pose (channels off)', **values)
        elif s.lying:
            body = status('virtual_tigerbug: body', WARN, 'lying on the ground: no leg carries the body',
                          **values)
        elif s.falls:
            body = status('virtual_tigerbug: body', WARN,
                          f'standing after {s.falls} fall(s); margin {s.margin * 1000:.1f} mm', **values)
        elif s.slip.any():
            body = status('virtual_tigerbug: body', WARN, 'feet slipping', **values)
        else:
            body = status('virtual_tigerbug: body', OK,
                          f'standing on {int(s.contacts.sum())} feet, margin {s.margin * 1000:.1f} mm', **values)
        emu = self.emulator
        link = status('virtual_tigerbug: link', OK if emu.running else ERROR,
                      f'SSC-32 emulator on {emu.port}' if emu.running else 'emulator stopped',
                      port_link=prm.port_link, baud=prm.baud, rx_bytes=emu.rx_bytes,
                      lines=emu.line_count, calibration=self.calibration.source,
                      first_pose='yes' if self._first_pose_at is not None else 'no')
        return [body, link]

    def shutdown(self) -> None:
        self.emulator.stop()


def main(args=None) -> int:
    try:
        return run_node(VirtualTigerBug, args=args, on_shutdown=lambda node: node.shutdown())
    except CalibrationError as exc:
        print(f'virtual_tigerbug: calibration refused: {exc}', file=sys.stderr, flush=True)
        return 1
    except (FileExistsError, OSError) as exc:
        print(f'virtual_tigerbug: cannot create the emulator port: {exc}', file=sys.stderr, flush=True)
        return 1


if __name__ == '__main__':
    sys.exit(main())
