"""virtual_tigerbug: a virtual TigerBug behind an SSC-32 emulator on a pseudo-terminal.

The SSC-32 emulator (tigerbug.ssc32.emulator) creates a pty and a symlink to it at `port_link`, so
the real `ssc32_driver` connects to it unchanged (`-p port:=<port_link>`). Every `1/rate_hz` s the
emulator's current pulse widths (interpolated through the board's S/T group moves) are turned back
into joint angles with the same calibration the driver uses (Eq. B1 inverted; a channel without
pulse, P0, is a limp joint) and the body backend (tigerbug.sim, `physics`) takes them for the time
that passed:
  mujoco     (default) the physics-based robot: RS-1270 servos, masses, friction, terrain, foot
             contact forces (tigerbug.sim.mujoco_body)
  kinematic  the ideal robot: the body moved so that the feet on the ground stay put, planar
             ground only (tigerbug.sim.body_motion)
Until the board has received its first pose (every channel off) the body lies on the ground; the
diagnostics say so. Relaxed servos later (P0 on every channel) are "powered down": the body rests
on its belly, which is no fall.

Topics (relative names):
  pub ground_truth/odom  nav_msgs/Odometry: frame `odom` (gravity-aligned, z up, origin on the
                   ground under the start position) -> child `base_link`; pose, and twist in
                   base_link. The simulation's exact pose (covariances 0); the robot's own estimate,
                   the leg odometry, is gait_controller's `odom`.
  pub ground_truth/joint_states  sensor_msgs/JointState: the joints' actual angles (rad), velocities
                   and servo torques (N m) from the simulation, in JOINT_NAMES order. Ground truth
                   the SSC-32 cannot report: nothing in the control path may use it (compare it
                   with joint_states to see a servo lag or stall).
  pub foot_contacts  tigerbug_msgs/FootContacts (sensor QoS: best effort): per foot, leg 1 first,
                   the contact switch (normal force above `contact_threshold` N) and the normal
                   force in N. The kinematic body reports its static load share.
  pub imu          (sensor-data QoS: best effort) sensor_msgs/Imu at `imu_rate_hz`, frame base_link (tigerbug.sim.imu):
                   orientation = the body's attitude w.r.t. gravity (roll/pitch with Gaussian noise
                   of `imu_noise_stddev` rad: the inclinometer; yaw is the simulation's heading),
                   angular_velocity (+ `imu_gyro_stddev`), linear_acceleration = the specific force
                   (dynamic on mujoco, quasi-static on kinematic; + `imu_accel_stddev`);
                   covariances diag(stddev^2) (a floor of 1e-8)
  pub diagnostics  body (stability margin, contacts, forces, falls, slip, lying/standing/powered
                   down, servo lag) and link (pty, symlink, bytes received)
A fall (the support the legs gave had a negative stability margin and the body tipped over) is
logged as an error and counted in the diagnostics, never hidden. A MuJoCo failure (instability) is
logged with the parameters to look at and the body is re-seated; the node keeps running.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from tigerbug_msgs.msg import FootContacts

from tigerbug.config import parameter
from tigerbug.body import rotation_rpy, rpy_from_rotation
from tigerbug.model import JOINT_NAMES
from tigerbug.ros.convert import set_quaternion
from tigerbug.ros.diagnostics import ERROR, OK, WARN, Diagnostics, status
from tigerbug.ros.frames import FRAME_PREFIX, frame
from tigerbug.ros.main import run_node
from tigerbug.ros.params import ParameterSet, params_of
from tigerbug.sim import PHYSICS, Terrain, TerrainError, load_terrain, make_body
from tigerbug.sim.imu import ImuModel
from tigerbug.sim.mujoco_body import MujocoParams, PhysicsError
from tigerbug.ssc32.calibration import CalibrationError
from tigerbug.ssc32.emulator import Ssc32Emulator

from .calibration_file import load_calibration

PACKAGE = 'tigerbug_driver'

_T = Terrain()            # the terrain parameters' defaults are the terrain module's
_TERRAIN_PARAMS = {       # ROS parameter -> Terrain field (presets only; a YAML file gives its own)
    'terrain_start': 'start', 'terrain_height': 'height', 'terrain_run': 'run',
    'terrain_count': 'count', 'terrain_width': 'width', 'terrain_depth': 'depth',
    'terrain_angle': 'angle', 'terrain_rms': 'rms', 'terrain_feature': 'feature',
    'terrain_seed': 'seed',
}
_PHYSICS_PARAMS = {       # ROS parameter -> MujocoParams field (physics mujoco only)
    'friction': 'friction', 'body_mass': 'body_mass', 'backlash': 'backlash',
    'servo_kp': 'servo_kp', 'servo_kv': 'servo_kv', 'ankle_stiffness': 'ankle_stiffness',
    'contact_threshold': 'contact_threshold', 'physics_timestep': 'timestep',
}


_M = MujocoParams().__dict__


@dataclass(frozen=True)
class VirtualTigerBugParams:
    """virtual_tigerbug's parameters (ROS parameters of the same names)."""

    port_link: str = parameter('/tmp/tigerbug_ssc32', 'path of the symlink to the emulator pseudo-terminal '
        '(give it to ssc32_driver as `port`)', read_only=True)
    baud: int = parameter(115200, 'baud rate the emulated SSC-32 is set to', min=300, max=4_000_000, read_only=True)
    calibration: str = parameter('', 'calibration YAML, same format as ssc32_driver (empty: the shipped '
        'share/tigerbug_driver/config/calibration.yaml)', read_only=True)
    physics: str = parameter('mujoco', 'body backend: mujoco (rigid-body dynamics, servos, friction, '
        'terrain, foot forces) or kinematic (the ideal robot, planar ground only)', choices=PHYSICS, read_only=True)
    terrain: str = parameter('flat', 'terrain: a preset (flat, slope, steps, rubble, gap, ramp; sized by the '
        'terrain_* parameters) or the path of a terrain YAML file (which gives its own sizes)', read_only=True)
    terrain_start: float = parameter(
        _T.start, 'm ahead (+x) of the start where steps, gap or ramp begin', min=-10.0, max=100.0, read_only=True)
    terrain_height: float = parameter(
        _T.height, 'm: rise of each step; height of the ramp\'s plateau', min=0.0, max=0.3, read_only=True)
    terrain_run: float = parameter(
        _T.run, 'm: tread of each step; length of the ramp\'s plateau', min=0.01, max=100.0, read_only=True)
    terrain_count: int = parameter(_T.count, 'steps up (then as many down)', min=1, max=100, read_only=True)
    terrain_width: float = parameter(
        _T.width, 'm: width of the gap along the path', min=0.0, max=10.0, read_only=True)
    terrain_depth: float = parameter(_T.depth, 'm: depth of the gap', min=0.0, max=0.5, read_only=True)
    terrain_angle: float = parameter(_T.angle, 'rad: inclination of the ramp', min=0.001, max=0.8, read_only=True)
    terrain_rms: float = parameter(_T.rms, 'm: RMS height of the rubble', min=0.0, max=0.1, read_only=True)
    terrain_feature: float = parameter(
        _T.feature, 'm: feature size (correlation length) of the rubble', min=0.005, max=1.0, read_only=True)
    terrain_seed: int = parameter(0, 'random seed of the rubble', min=0, read_only=True)
    slope_roll: float = parameter(0.0, 'tilt of the whole terrain about x, rad (a change re-seats the body); '
        'with terrain slope and both 0: the preset\'s 10 deg pitch', min=-0.6, max=0.6)
    slope_pitch: float = parameter(
        0.0, 'tilt of the whole terrain about y, rad (a change re-seats the body)', min=-0.6, max=0.6)
    friction: float = parameter(_M['friction'], 'mujoco: Coulomb friction foot-ground (default: rubber on carpet, '
        'an estimate)', min=0.0, max=5.0, read_only=True)
    body_mass: float = parameter(_M['body_mass'], 'mujoco: kg of the body without servos (plates, SSC-32, '
        'batteries; an estimate)', min=0.05, max=20.0, read_only=True)
    com_x: float = parameter(
        _M['com'][0], 'mujoco: m, the body\'s centre of mass in base_link', min=-0.1, max=0.1, read_only=True)
    com_y: float = parameter(
        _M['com'][1], 'mujoco: m, the body\'s centre of mass in base_link', min=-0.1, max=0.1, read_only=True)
    com_z: float = parameter(
        _M['com'][2], 'mujoco: m, the body\'s centre of mass in base_link', min=-0.1, max=0.1, read_only=True)
    backlash: float = parameter(
        _M['backlash'], 'mujoco: rad of gear play per servo (0: none)', min=0.0, max=0.2, read_only=True)
    servo_kp: float = parameter(_M['servo_kp'], 'mujoco: servo stiffness, N m/rad (stall torque 3.43 N m caps '
        'it)', min=0.1, max=10000.0, read_only=True)
    servo_kv: float = parameter(_M['servo_kv'], 'mujoco: servo damping, N m s/rad (on top of the motor\'s '
        'back-EMF)', min=0.0, max=100.0, read_only=True)
    ankle_stiffness: float = parameter(_M['ankle_stiffness'], 'mujoco: N m/rad, the foot link\'s deflection at '
        'the ankle (thesis 6.3.1; 0: rigid)', min=0.0, max=1e5, read_only=True)
    contact_threshold: float = parameter(_M['contact_threshold'], 'mujoco: N of normal force above which a '
        'foot counts as touching', min=0.0, max=100.0, read_only=True)
    physics_timestep: float = parameter(
        _M['timestep'], 'mujoco: s per physics step', min=1e-4, max=0.01, read_only=True)
    rate_hz: float = parameter(50.0, 'simulation steps per second', min=1.0, max=1000.0, read_only=True)
    imu_rate_hz: float = parameter(
        50.0, 'inclinometer (imu) messages per second', min=0.1, max=1000.0, read_only=True)
    imu_noise_stddev: float = parameter(
        0.002, 'inclinometer noise on roll and pitch, rad (1 sigma)', min=0.0, max=0.5)
    imu_gyro_stddev: float = parameter(0.01, 'gyro noise, rad/s (1 sigma)', min=0.0, max=10.0)
    imu_accel_stddev: float = parameter(0.1, 'accelerometer noise, m/s^2 (1 sigma)', min=0.0, max=10.0)
    seed: int = parameter(0, 'random seed of the IMU noise (0: from the clock)', min=0)
    contact_tolerance: float = parameter(0.001, 'kinematic: m a foot may be above the ground and still touch '
        'it; lift, slip and fall tolerances scale with it (the SSC-32 1 us steps move a foot '
        '~0.8 mm)', min=1e-5, max=0.02, read_only=True)
    belly_height: float = parameter(
        0.03, 'm from base_link down to the body plate the robot lies on', min=0.0, max=0.2, read_only=True)
    odom_frame: str = parameter('odom', 'frame id of odom', read_only=True)
    base_frame: str = parameter('base_link', 'child frame id of odom, frame id of imu', read_only=True)
    diagnostics_period: float = parameter(
        1.0, 'seconds between diagnostics messages', min=0.05, max=60.0, read_only=True)


PARAMS = [
    *params_of(VirtualTigerBugParams),
    FRAME_PREFIX,
]

#: The longest simulated time one step takes up (a starved timer): the simulation falls behind
#: the wall clock rather than integrating a long gap with one frozen pose.
MAX_STEP_S = 0.1


def terrain_from_params(values: dict) -> Terrain:
    """The terrain the parameters describe (TerrainError naming the parameter if not)."""
    spec = values['terrain'].strip()
    tilt = {}
    if values['slope_roll'] or values['slope_pitch']:
        tilt = {'roll': values['slope_roll'], 'pitch': values['slope_pitch']}
    if spec in ('flat', 'slope', 'steps', 'rubble', 'gap', 'ramp'):
        sizes = {field: values[name] for name, field in _TERRAIN_PARAMS.items()}
        sizes = {k: (float(v) if k not in ('count', 'seed') else int(v)) for k, v in sizes.items()}
        try:
            return load_terrain(spec, **sizes, **tilt)
        except TerrainError as exc:
            raise TerrainError(f'terrain {spec}: {exc} (terrain_* parameters)') from None
    return load_terrain(spec, **tilt)


def body_from_params(values: dict, terrain: Terrain):
    """The body backend the parameters describe."""
    if values['physics'] == 'kinematic':
        return make_body('kinematic', terrain=terrain, contact_tolerance=values['contact_tolerance'],
                         belly_height=values['belly_height'])
    options = {field: values[name] for name, field in _PHYSICS_PARAMS.items()}
    options['com'] = (values['com_x'], values['com_y'], values['com_z'])
    return make_body('mujoco', terrain=terrain, belly_height=values['belly_height'], **options)



def _mm(metres: float) -> str:
    """A length for a log line: '12.3 mm', or 'none' (no support polygon: -inf)."""
    return f'{metres * 1000:.1f} mm' if math.isfinite(metres) else 'none'

class VirtualTigerBug(Node):
    def __init__(self):
        super().__init__('virtual_tigerbug')
        self.params = ParameterSet(self, PARAMS, on_change=self._on_params)
        prm = self.params
        self.calibration = load_calibration(prm.calibration, self.get_logger())
        self.terrain = terrain_from_params(prm.as_dict())
        self.body = body_from_params(prm.as_dict(), self.terrain)
        self.state = self.body.state
        self.imu = ImuModel(prm.imu_noise_stddev, prm.imu_gyro_stddev, prm.imu_accel_stddev,
                            seed=prm.seed or None)
        self._odom = self.create_publisher(Odometry, 'ground_truth/odom', 10)
        self._joints = self.create_publisher(JointState, 'ground_truth/joint_states', 10)
        self._contacts = self.create_publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data)
        self._imu = self.create_publisher(Imu, 'imu', qos_profile_sensor_data)   # REP-2003
        self.emulator = Ssc32Emulator(link_path=prm.port_link, baud=prm.baud)
        self.emulator.start()
        self._first_pose_at: float | None = None
        self._last_fall: tuple[float, float] | None = None       # (sim time, margin)
        self._logged_falls = 0
        self._powered_down = False
        self._physics_errors = 0
        self._last_t = time.monotonic()
        self._steps = 0
        self.create_timer(1.0 / prm.rate_hz, self._step)
        self.create_timer(1.0 / prm.imu_rate_hz, self._publish_imu)
        self._diag = Diagnostics(self, self._report, period=prm.diagnostics_period)
        self.get_logger().info(
            f'virtual TigerBug: SSC-32 emulator on {self.emulator.port} -> '
            f'{Path(prm.port_link).resolve() if Path(prm.port_link).exists() else "?"} at {prm.baud} '
            f'baud (calibration: {self.calibration.source}); physics {prm.physics}; terrain '
            f'{self.terrain.describe()}; {prm.rate_hz:g} Hz; the body lies on the ground until '
            f'the board receives a pose')

    def _on_params(self, values: dict) -> str | None:
        if (values['slope_roll'], values['slope_pitch']) != (self.params.slope_roll, self.params.slope_pitch):
            try:
                terrain = terrain_from_params(values)
            except TerrainError as exc:
                return str(exc)
            x, y, yaw = self._place()
            try:
                body = body_from_params(values, terrain)
            except (TerrainError, PhysicsError) as exc:
                return str(exc)
            self.body, self.terrain = body, terrain
            self.body.reset(x, y, yaw)
            self.state = self.body.state
            self.get_logger().info(f"ground slope now roll {values['slope_roll']:.4f} pitch "
                                   f"{values['slope_pitch']:.4f} rad; body re-seated")
        if values['imu_noise_stddev'] != self.params.imu_noise_stddev or \
                values['imu_gyro_stddev'] != self.params.imu_gyro_stddev or \
                values['imu_accel_stddev'] != self.params.imu_accel_stddev:
            self.imu = ImuModel(values['imu_noise_stddev'], values['imu_gyro_stddev'],
                                values['imu_accel_stddev'], seed=self.params.seed or None)
        return None

    def _place(self) -> tuple[float, float, float]:
        """Where the body is, as ``Body.reset`` takes it: terrain-plane x, y and the heading."""
        t = self.terrain
        local = rotation_rpy(t.roll, t.pitch, 0.0).T @ np.asarray(self.state.position)
        _, _, yaw = rpy_from_rotation(self.state.rotation)
        return float(local[0]), float(local[1]), yaw

    # ---- simulation ----
    def _step(self) -> None:
        now = time.monotonic()
        # the stamp of what this step publishes: the time of the state it computes, which takes
        # the pulse widths the board outputs now (not the time the step ends: a MuJoCo step takes
        # milliseconds, and the gait controller matches foot_contacts to its joint targets by it)
        stamp = self.get_clock().now().to_msg()
        dt, self._last_t = now - self._last_t, now
        try:
            angles = self.calibration.angles_from_widths(self.emulator.pulse_widths())
            state = self.body.step(angles, min(max(dt, 1e-4), MAX_STEP_S))
        except Exception as exc:  # noqa: BLE001 - a bad step must not kill the robot
            self._physics_errors += 1
            self.get_logger().error(f'simulation step failed: {exc}; the body is re-seated',
                                    throttle_duration_sec=2.0)
            self.body.reset(*self._place())
            return
        self._steps += 1
        if self._first_pose_at is None and state.powered.any():
            self._first_pose_at = state.time
            self.get_logger().info('first pose received: the legs carry the body'
                                   if state.contacts.any() else 'first pose received')
        if self._first_pose_at is not None and state.powered_down != self._powered_down:
            self._powered_down = state.powered_down
            self.get_logger().info('powered down: every servo relaxed, the body sinks onto its belly '
                                   '(not a fall)' if state.powered_down else 'servos powered again')
        if state.fell:
            if state.falls > self._logged_falls:             # one log line per fall event
                self._logged_falls = state.falls
                self.get_logger().error(
                    f'FALL #{int(state.falls)}: stability margin {_mm(state.margin)} with legs '
                    f'{[int(k) + 1 for k in np.flatnonzero(~state.contacts)]} off the ground; the body tipped over')
            self._last_fall = (state.time, state.margin)
        self.state = state
        self._publish_odom(state, stamp)
        self._publish_contacts(state, stamp)
        self._publish_joints(state, stamp)

    def _publish_odom(self, s, stamp) -> None:
        prm = self.params
        msg = Odometry()
        msg.header.stamp = stamp
        msg.header.frame_id = frame(prm.frame_prefix, prm.odom_frame)
        msg.child_frame_id = frame(prm.frame_prefix, prm.base_frame)
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = (float(v) for v in s.position)
        set_quaternion(p.orientation, *rpy_from_rotation(s.rotation))
        v = s.rotation.T @ s.linear_velocity                # twist in the child frame
        msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = (float(x) for x in v)
        w = s.angular_velocity
        msg.twist.twist.angular.x, msg.twist.twist.angular.y, msg.twist.twist.angular.z = (float(x) for x in w)
        self._odom.publish(msg)

    def _publish_contacts(self, s, stamp) -> None:
        msg = FootContacts()
        msg.header.stamp = stamp
        msg.header.frame_id = frame(self.params.frame_prefix, self.params.base_frame)
        msg.contact = [bool(c) for c in s.contacts]
        forces = s.forces if s.forces is not None else np.zeros(6)
        msg.force = [float(f) for f in forces]
        self._contacts.publish(msg)

    def _publish_joints(self, s, stamp) -> None:
        if s.joint_angles is None:
            return
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = list(JOINT_NAMES)
        # a limp joint of the kinematic body has no defined angle: NaN, as JointState allows
        msg.position = [float(v) for v in s.joint_angles]
        if s.joint_velocities is not None:
            msg.velocity = [float(v) for v in s.joint_velocities]
        if s.joint_torques is not None:
            msg.effort = [float(v) for v in s.joint_torques]
        self._joints.publish(msg)

    def _publish_imu(self) -> None:
        s = self.state
        r = self.imu.read(s)
        msg = Imu()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = frame(self.params.frame_prefix, self.params.base_frame)
        msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = r.orientation
        msg.orientation_covariance = list(r.orientation_covariance)
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (float(x) for x in r.angular_velocity)
        msg.angular_velocity_covariance = list(r.angular_velocity_covariance)
        a = r.linear_acceleration
        msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = (float(x) for x in a)
        msg.linear_acceleration_covariance = list(r.linear_acceleration_covariance)
        self._imu.publish(msg)

    # ---- diagnostics ----
    def _report(self):
        s = self.state
        prm = self.params
        roll, pitch, yaw = rpy_from_rotation(s.rotation)
        forces = s.forces if s.forces is not None else np.zeros(6)
        lag = np.nanmax(np.abs(s.stall)) if s.stall is not None and np.isfinite(s.stall).any() else math.nan
        values = dict(
            physics=prm.physics, terrain=self.terrain.describe(),
            stability_margin_m=f'{s.margin:.4f}' if math.isfinite(s.margin) else 'n/a',
            contacts=''.join('1' if c else '0' for c in s.contacts),
            foot_forces_n=' '.join(f'{f:.2f}' for f in forces),
            powered_legs=''.join('1' if c else '0' for c in s.powered),
            falls=s.falls,
            last_fall_time_s=f'{self._last_fall[0]:.2f}' if self._last_fall else 'none',
            last_fall_margin_m=f'{self._last_fall[1]:.4f}' if self._last_fall else 'none',
            slip_total_m=' '.join(f'{v:.4f}' for v in s.slip_total),
            slipping_legs=''.join('1' if c else '0' for c in s.slip > 0),
            max_servo_lag_rad=f'{lag:.4f}' if math.isfinite(lag) else 'n/a',
            attitude_roll_deg=f'{math.degrees(roll):.2f}', attitude_pitch_deg=f'{math.degrees(pitch):.2f}',
            x_m=f'{s.position[0]:.4f}', y_m=f'{s.position[1]:.4f}', z_m=f'{s.position[2]:.4f}',
            yaw_rad=f'{yaw:.4f}', slope_roll=prm.slope_roll, slope_pitch=prm.slope_pitch,
            sim_time_s=f'{s.time:.2f}', steps=self._steps, physics_errors=self._physics_errors)
        if s.falls and s.fell:
            body = status('virtual_tigerbug: body', ERROR,
                          f'falling: stability margin {_mm(s.margin)} ({int(s.falls)} falls)', **values)
        elif not s.powered.any() and self._first_pose_at is None:
            body = status('virtual_tigerbug: body', WARN,
                          'lying on the ground: the board has not received a pose (channels off)', **values)
        elif not s.powered.any():
            body = status('virtual_tigerbug: body', WARN,
                          'powered down: every servo relaxed, resting on its belly (not a fall)'
                          if s.belly_contact else 'powered down: every servo relaxed (not a fall)', **values)
        elif s.lying:
            body = status('virtual_tigerbug: body', WARN, 'lying on the ground: no leg carries the body',
                          **values)
        elif s.falls:
            body = status('virtual_tigerbug: body', WARN,
                          f'standing after {int(s.falls)} fall(s); margin {_mm(s.margin)}', **values)
        elif s.slip.any():
            body = status('virtual_tigerbug: body', WARN, 'feet slipping', **values)
        else:
            body = status('virtual_tigerbug: body', OK,
                          f'standing on {int(s.contacts.sum())} feet, margin {_mm(s.margin)}', **values)
        emu = self.emulator
        linked = os.path.exists(prm.port_link)            # the symlink, and the pty behind it
        if linked != getattr(self, '_linked', True):
            if linked:
                self.get_logger().info(f'port link {prm.port_link} is back')
            else:
                self.get_logger().error(f'port link {prm.port_link} was removed: the driver cannot '
                                        'reach the emulator by that path')
            self._linked = linked
        link = status('virtual_tigerbug: link', OK if emu.running and linked else ERROR,
                      (f'SSC-32 emulator on {emu.port}' if linked else
                       f'port link {prm.port_link} removed (emulator on {emu.port})')
                      if emu.running else 'emulator stopped',
                      port_link=prm.port_link, baud=prm.baud, rx_bytes=emu.rx_bytes,
                      lines=emu.line_count, calibration=self.calibration.source,
                      first_pose='yes' if self._first_pose_at is not None else 'no')
        return [body, link]

    def shutdown(self) -> None:
        self.emulator.stop()


def main(args=None) -> int:
    return run_node(VirtualTigerBug, args=args, on_shutdown=lambda node: node.shutdown(),
                    refused=[(CalibrationError, 'calibration refused'), (TerrainError, 'terrain refused'),
                             (PhysicsError, 'physics refused'),
                             ((FileExistsError, OSError), 'cannot create the emulator port')],
                    program='virtual_tigerbug')


if __name__ == '__main__':
    sys.exit(main())
