"""gait_controller: cmd_vel + body_pose -> joint_targets, at rate_hz (docs/interface.md).

A thin node around ``tigerbug.controller.Controller`` (the ROS-free core): parameters, topics,
services and a wall-clock timer. Subscribes `cmd_vel` (geometry_msgs/Twist, or TwistStamped with
``cmd_vel_stamped:=true``), `body_pose` (geometry_msgs/PoseStamped) and `foot_contacts`
(tigerbug_msgs/FootContacts, sensor QoS: the lift rule and the free gait use them while fresh,
``use_foot_contacts``, ``foot_contacts_timeout``); publishes `joint_targets`
(sensor_msgs/JointState, the 18 joints of tigerbug.model.JOINT_NAMES, rad), `gait_state`
(tigerbug_msgs/GaitState) and `odom` (nav_msgs/Odometry: leg odometry, tigerbug.odometry, dead
reckoning from the stance feet commanded, ``odom_frame`` -> ``base_frame``, with a covariance that
grows with the distance walked and the angle turned) every cycle and `diagnostics` once a second; services `~/set_gait`
(tigerbug_msgs/SetGait), `~/home`, `~/stand`, `~/sit` (std_srvs/Trigger).

Start-up: the resting pose (body down, as after power-on) is the first thing published, so the
SSC-32's first move (which snaps) is to where the robot already lies. With ``stand_on_start`` the
node waits until something subscribes to `joint_targets`, holds the resting pose ``startup_hold``
seconds more, then rises over ``stand_time``.
"""
from __future__ import annotations

import os
import sys
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from tigerbug.config import from_values, parameter
from tigerbug.controller import Controller, ControllerConfig, validate_config
from tigerbug.gait import gait_names
from tigerbug.gait.base import GaitParams
from tigerbug.gait.free_rules import PRESETS, FreeRules, rule_fields
from tigerbug.model import JOINT_NAMES
from tigerbug.odometry import LegOdometry, OdometryNoise
from tigerbug.ros.convert import body_pose_of, joint_positions
from tigerbug.ros.diagnostics import ERROR, OK, WARN, Diagnostics, status
from tigerbug.ros.frames import FRAME_PREFIX, frame, unprefixed
from tigerbug.ros.stamps import stamp_problem
from tigerbug.ros.wire import STAMP_FIELDS, JointStateWire, Prefilled
from tigerbug.ros.main import run_node
from tigerbug.ros.params import Param, ParameterSet, params_of
from tigerbug_msgs.msg import FootContacts, GaitState
from tigerbug_msgs.srv import SetGait

_D = ControllerConfig()

# cmd_vel is a stream whose newest value is all that counts: best effort. A reliable reader is sent
# every command its writer still holds once a lost link comes back, and the robot would walk on
# stale commands after a network outage (tigerbug_driver/test/test_driver_network.py). Best effort
# matches reliable and best-effort publishers alike.
CMD_VEL_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
_G = GaitParams()


def _known_gait(name: str) -> str | None:
    return None if name in gait_names() else f"unknown gait {name!r}; known: {', '.join(gait_names())}"


@dataclass(frozen=True)
class GaitControllerNodeParams:
    """gait_controller's own parameters (the controller's, the gait's and the odometry's are ControllerConfig's, GaitParams' and OdometryNoise's)."""

    gait: str = parameter(_D.gait, 'gait: ' + ' | '.join(gait_names()), validator=_known_gait)
    stand_on_start: bool = parameter(True, 'rise from the resting pose right after start-up')
    startup_hold: float = parameter(
        0.5, 's the resting pose is held once joint_targets has a subscriber', min=0.0, max=30.0)
    cmd_vel_stamped: bool = parameter(False, 'cmd_vel is geometry_msgs/TwistStamped instead of Twist (the same '
        'name in teleop_keyboard and teleop_joy)')
    cmd_vel_max_age: float = parameter(
        0.5, 's: a TwistStamped older than this is refused (stale)', min=0.001, max=60.0)
    cmd_vel_max_future: float = parameter(
        0.2, 's: a TwistStamped stamped further ahead than this is refused', min=0.0, max=60.0)
    odom_frame: str = parameter('odom', 'frame id of odom (the leg odometry\'s fixed frame)', read_only=True)
    base_frame: str = parameter('base_link', 'child frame id of odom, frame id of gait_state', read_only=True)
    publish_tf: bool = parameter(True, 'also broadcast odom -> base_link on /tf from the leg odometry (off when '
        'another estimator, e.g. robot_localization, owns that transform)', read_only=True)
    realtime_priority: int = parameter(
        0, 'SCHED_FIFO priority of the control thread (1-99; 0: normal scheduling)', min=0, max=99, read_only=True)


PARAMS = [
    *params_of(GaitControllerNodeParams),
    *params_of(ControllerConfig),
    *params_of(GaitParams),
    FRAME_PREFIX,
    *params_of(OdometryNoise),
]


#: ``free_rules``: the preset that sets every ``free.<rule>`` at once (start-up: the rules' defaults;
#: at run time: the node sets them all to the preset).
PRESET_PARAM = Param('free_rules', 'default', 'free gait rules preset: default (TigerBug\'s) | thesis '
                     '(every free.* rule at the thesis\' literal reading); sets all free.* parameters',
                     choices=PRESETS)
RULE_PREFIX = 'free.'


def rule_params(rules: FreeRules) -> list[Param]:
    """One parameter ``free.<name>`` per switch of FreeRules, its default from ``rules``."""
    return [Param(RULE_PREFIX + name, getattr(rules, name), 'free gait rule: ' + description,
                  **limits) for name, _, description, limits in rule_fields()]


def rules_from(values: dict) -> FreeRules:
    """The FreeRules of the ``free.*`` parameter values (a missing one: the default's)."""
    return FreeRules().with_values({name: values[RULE_PREFIX + name] for name, *_ in rule_fields()
                                    if RULE_PREFIX + name in values})


def config_from(values: dict) -> ControllerConfig:
    """The ControllerConfig of the node's parameter values (tigerbug.config: one place per parameter)."""
    gp = from_values(GaitParams, values, free_rules=rules_from(values))
    return from_values(ControllerConfig, values, gait=values['gait'], gait_params=gp)


#: s a new controller looks for another one (discovery on one host takes ~0.3 s, over 1 s on a
#: loaded machine), and waits for the driver's latched joint_states (the pose to start from) once
#: joint_targets has a subscriber
DISCOVERY_WAIT = 2.0
#: s after start during which a rival found late still stops a new controller (_check_rival_late)
RIVAL_WINDOW = 10.0
_LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


#: joint_targets' names, as JointStateWire compares them each cycle
_JOINT_NAMES = list(JOINT_NAMES)


class GaitStateWire:
    """gait_state of a cycle as serialized bytes: tigerbug_msgs/GaitState of a ControlOutput,
    header.frame_id ``frame_id``; one template per (gait, pattern, state), which change seldom."""

    FIELDS = [*STAMP_FIELDS, ('leg_mode', '6B'), ('restrictedness', '6d'), ('cycle', 'Q'), ('stability_margin', 'd'),
              ('vx', 'd'), ('vy', 'd'), ('wz', 'd'), ('phase', '6d'), ('converged_cycle', 'Q')]
    #: templates kept (a few gaits x patterns x states; past it, they are made again)
    KEPT = 64

    def __init__(self, frame_id: str):
        self.frame_id = frame_id
        self._templates: dict[tuple[str, str, str], Prefilled] = {}

    def serialized(self, out, stamp) -> bytes:
        key = (out.gait, out.pattern, out.state)
        wire = self._templates.get(key)
        if wire is None:
            if len(self._templates) >= self.KEPT:
                self._templates.clear()
            msg = GaitState(gait=out.gait, pattern=out.pattern, state=out.state)
            msg.header.frame_id = self.frame_id
            wire = self._templates[key] = Prefilled(msg, self.FIELDS)
        vx, vy, wz = out.velocity
        # the conversions the message's own field setters make
        return wire.serialized([stamp.sec, stamp.nanosec, np.array(out.modes, dtype=np.uint8).tobytes(),
                                np.array(out.restrictedness, dtype=np.float64).tobytes(), int(out.cycle),
                                float(out.stability_margin), vx, vy, wz,
                                np.array(out.phase, dtype=np.float64).tobytes(), int(out.converged_cycle)])


class RivalController(RuntimeError):
    """Another gait controller (or another joint_targets publisher) is running."""


class GaitController(Node):
    def __init__(self, **options):
        # options: rclpy's Node options (a composed process gives each node its own cli_args)
        super().__init__('gait_controller', **options)
        self._refuse_if_rival()
        # free_rules first: its preset gives the free.* rules their defaults, so that a rule given
        # with -p on top of free_rules:=thesis still wins
        self.preset = ParameterSet(self, [PRESET_PARAM], on_change=self._on_preset, check_unknown=False)
        self._rule_params = rule_params(FreeRules.preset(self.preset.free_rules))
        self.params = ParameterSet(self, PARAMS + self._rule_params, on_change=self._on_params,
                                   also_known=[PRESET_PARAM.name])
        cfg = config_from(self.params.as_dict())
        reason = validate_config(cfg)
        invalid_start = bool(reason)
        if invalid_start:
            self.get_logger().error(f'parameters rejected ({reason}); using the defaults')
            cfg = config_from({p.name: p.default for p in PARAMS})
        self.ctl = Controller(cfg)
        self.odometry = LegOdometry(cfg.rate_hz, self._odometry_noise(self.params.as_dict()))
        prefix = self.params.frame_prefix
        self._odom_frame = frame(prefix, self.params.odom_frame)
        self._base_frame = frame(prefix, self.params.base_frame)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pub_joints = self.create_publisher(JointState, 'joint_targets', 10)
        self._joint_wire = JointStateWire()
        self._state_wire = GaitStateWire(self._base_frame)
        self.pub_state = self.create_publisher(GaitState, 'gait_state', 10)
        self.pub_odom = self.create_publisher(Odometry, 'odom', 10)
        self.pub_tf = self.create_publisher(TFMessage, '/tf', 100) if self.params.publish_tf else None
        self._odom = Odometry()
        self._odom.header.frame_id = self._odom_frame
        self._odom.child_frame_id = self._base_frame
        tf = TransformStamped()
        tf.header.frame_id, tf.child_frame_id = self._odom_frame, self._base_frame
        self._tf = TFMessage(transforms=[tf])
        self.create_subscription(PoseStamped, 'body_pose', self._on_body_pose, 10)
        # the driver's state: servo power (relaxed -> rest, no rise without the board) and the last
        # commanded pose (a restarted controller starts from it, no jump to the resting pose)
        self.create_subscription(String, 'servo_power', self._on_servo_power, _LATCHED)
        self._resume_sub = self.create_subscription(JointState, 'joint_states', self._on_joint_states,
                                                    _LATCHED)
        # foot contact (virtual_tigerbug's touch sensors, sensor QoS): the lift rule and the free
        # gait use it while it is fresh; no publisher: blind. Subscribed only while
        # use_foot_contacts is true: a 50 Hz topic nobody reads still costs the node its taking
        # (bench/ros_floor.py --add foot_contacts)
        self._contacts_sub = None
        self._subscribe_foot_contacts(self.params.use_foot_contacts)
        self._started_at = time.monotonic()
        self._next_rival_check = self._started_at
        self._decided = False
        self._decide_since: float | None = None
        self._cmd_sub = None
        self._stamped = None
        self._wrong_type: set[str] = set()
        self._subscribe_cmd_vel(self.params.cmd_vel_stamped)
        self.create_service(SetGait, '~/set_gait', self._srv_set_gait)
        self.create_service(Trigger, '~/home', self._srv_home)
        self.create_service(Trigger, '~/stand', self._srv_stand)
        self.create_service(Trigger, '~/sit', self._srv_sit)
        # timing statistics of the node's own timer (the bench reads them from diagnostics)
        self._periods: deque[float] = deque(maxlen=1000)
        self._last_tick: float | None = None
        self._ticks = 0
        self._held = 0
        self._scaled = 0
        self._rejected = 0
        self._errors = 0
        self._held_reported = 0
        self._subscriber_since: float | None = None
        self._auto_stand = bool(self.params.stand_on_start)
        self._waiting_logged = False
        self._timer = None
        self._rate = 0.0
        self._set_priority(int(self.params.realtime_priority))
        self._make_timer(cfg.rate_hz)
        self.diagnostics = Diagnostics(self, self._report)
        self._last_out = None
        if invalid_start:           # show what is in use: the defaults
            self.set_parameters_atomically([Parameter(p.name, value=p.default) for p in PARAMS
                                            if not p.read_only and self.params.as_dict()[p.name] != p.default])
        self.get_logger().info(
            f'gait_controller: gait {cfg.gait}, {cfg.rate_hz:g} Hz, resting; '
            f'{"will stand once joint_targets has a subscriber" if self._auto_stand else "call ~/stand to rise"}')

    # ---- set-up helpers ----
    def _refuse_if_rival(self) -> None:
        """Two controllers interleave their joint targets (the robot falls): refuse to start if
        another gait_controller or any joint_targets publisher is already running."""
        deadline = time.monotonic() + DISCOVERY_WAIT
        while True:
            why = self._rival(own_publishers=0)
            if why:
                raise RivalController(why)
            if time.monotonic() >= deadline:
                return
            time.sleep(0.05)

    def _rival(self, own_publishers: int) -> str | None:
        """Why another controller is running (another gait_controller of this name, or a
        joint_targets publisher beside this node's ``own_publishers``), or None."""
        ns = self.get_namespace()
        others = [n for n, s in self.get_node_names_and_namespaces() if n == self.get_name() and s == ns]
        pubs = self.get_publishers_info_by_topic(self.resolve_topic_name('joint_targets'))
        if len(others) <= 1 and len(pubs) <= own_publishers:
            return None
        who = ', '.join(sorted({f'{r.node_namespace.rstrip("/")}/{r.node_name}' for r in pubs}))
        return ('another controller is running: '
                + (f'joint_targets is published by {who}' if len(pubs) > own_publishers else
                   f'a node {ns.rstrip("/")}/{self.get_name()} exists')
                + '; stop it first (two controllers would interleave their joint targets)')

    def _check_rival_late(self, now: float) -> None:
        """Discovery of a running graph can take longer than DISCOVERY_WAIT on a loaded machine:
        for RIVAL_WINDOW s after start another gait_controller found late still stops this
        (newer) node; the older one, past its window, keeps running (and the driver holds while
        both publish). Other joint_targets publishers found late (a tool, a test) are the
        driver's to hold against, not a reason for a running controller to stop."""
        if now - self._started_at >= RIVAL_WINDOW or now < self._next_rival_check:
            return
        self._next_rival_check = now + 0.25
        ns = self.get_namespace()
        if sum(1 for n, s in self.get_node_names_and_namespaces() if n == self.get_name() and s == ns) > 1:
            raise RivalController(f'another controller is running: a node {ns.rstrip("/")}/{self.get_name()} '
                                  'exists; stop it first (two controllers would interleave their joint targets)')

    def _on_servo_power(self, msg: String) -> None:
        try:
            what = self.ctl.set_power(msg.data)
        except ValueError as exc:
            self.get_logger().warn(f'servo_power ignored: {exc}', throttle_duration_sec=2.0)
            return
        self.get_logger().info(f'servo power: {msg.data}' + (f'; {what}' if what else ''))

    def _on_foot_contacts(self, msg: FootContacts) -> None:
        stamp = msg.header.stamp
        try:            # the time of the state they describe (a zero stamp: unstamped, of the last cycle)
            self.ctl.set_foot_contacts(list(msg.contact), list(msg.force),
                                       stamp.sec + 1e-9 * stamp.nanosec if stamp.sec or stamp.nanosec else None)
        except ValueError as exc:
            self.get_logger().warn(f'foot_contacts ignored: {exc}', throttle_duration_sec=2.0)

    def _on_joint_states(self, msg: JointState) -> None:
        """Before the first target: start from the driver's last commanded pose."""
        if self._decided:
            return
        pos = dict(zip(msg.name, msg.position))
        if not all(n in pos for n in JOINT_NAMES):
            return                              # the driver drives only some servos: not a pose
        why = self.ctl.resume_from([pos[n] for n in JOINT_NAMES])
        self._decided = True
        if self.ctl.state != 'resting':
            self._auto_stand = False
        self.get_logger().info(f'started from the last commanded pose (joint_states): {why}')

    def _start_decided(self, now: float) -> bool:
        """Publish nothing until the last commanded pose is known, or DISCOVERY_WAIT s passed with
        nothing to resume (then the resting pose, the SSC-32's first move, as after power-up)."""
        if self._decided:
            return True
        if now - self._started_at < DISCOVERY_WAIT:
            return False
        if self.pub_joints.get_subscription_count() > 0:
            if self._decide_since is None:
                self._decide_since = now
            if now - self._decide_since < DISCOVERY_WAIT:
                return False
        self._decided = True
        return True

    def _set_priority(self, priority: int) -> None:
        """Real-time scheduling of this (the executor's) thread, so other load on the machine
        does not delay the control timer. Needs CAP_SYS_NICE; without it, a warning."""
        if priority <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            self.get_logger().info(f'control thread: SCHED_FIFO priority {priority}')
        except (OSError, AttributeError) as exc:
            self.get_logger().warn(f'realtime_priority {priority} not permitted ({exc}); normal scheduling')

    def _make_timer(self, rate_hz: float) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        self._rate = rate_hz
        self._timer = self.create_timer(1.0 / rate_hz, self._on_timer, clock=self._steady)
        self._periods.clear()
        self._last_tick = None

    def _subscribe_cmd_vel(self, stamped: bool) -> None:
        if self._cmd_sub is not None and stamped == self._stamped:
            return
        if self._cmd_sub is not None:
            self.destroy_subscription(self._cmd_sub)
        self._stamped = stamped
        if stamped:
            self._cmd_sub = self.create_subscription(TwistStamped, 'cmd_vel', self._on_twist_stamped, CMD_VEL_QOS)
        else:
            self._cmd_sub = self.create_subscription(Twist, 'cmd_vel', self._on_twist, CMD_VEL_QOS)

    def _subscribe_foot_contacts(self, use: bool) -> None:
        if use and self._contacts_sub is None:
            self._contacts_sub = self.create_subscription(
                FootContacts, 'foot_contacts', self._on_foot_contacts, qos_profile_sensor_data)
        elif not use and self._contacts_sub is not None:
            self.destroy_subscription(self._contacts_sub)
            self._contacts_sub = None

    # ---- parameters ----
    @staticmethod
    def _odometry_noise(values: dict) -> OdometryNoise:
        return from_values(OdometryNoise, values)

    def _on_preset(self, values: dict) -> str | None:
        """free_rules changed at run time: set every free.* parameter to the preset (just after
        this request is accepted, through the parameters' own validation)."""
        rules = FreeRules.preset(values['free_rules'])
        update = [Parameter(p.name, value=getattr(rules, p.name[len(RULE_PREFIX):]))
                  for p in self._rule_params]

        def apply():
            timer.cancel()
            self.destroy_timer(timer)
            result = self.set_parameters_atomically(update)
            if not result.successful:
                self.get_logger().error(f'free_rules {values["free_rules"]}: {result.reason}')
            else:
                self.get_logger().info(f'free gait rules: {values["free_rules"]} preset')

        timer = self.create_timer(0.0, apply, clock=self._steady)
        return None

    def _on_params(self, values: dict) -> str | None:
        cfg = config_from(values)
        reason = validate_config(cfg)
        if reason:
            return reason
        try:
            self.ctl.configure(cfg)
        except ValueError as exc:
            return str(exc)
        if cfg.rate_hz != self._rate:
            self._make_timer(cfg.rate_hz)
        self.odometry.rate_hz = cfg.rate_hz
        self.odometry.noise = self._odometry_noise(values)
        self._subscribe_cmd_vel(bool(values['cmd_vel_stamped']))
        self._subscribe_foot_contacts(cfg.use_foot_contacts)
        return None

    # ---- inputs ----
    def _on_twist_stamped(self, msg: TwistStamped) -> None:
        """The header honoured: a stale or future stamp, or a frame other than base_link, refuses it."""
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        now = self.get_clock().now().nanoseconds * 1e-9
        reason = stamp_problem(stamp, now, self.params.cmd_vel_max_age, self.params.cmd_vel_max_future)
        frame_id = msg.header.frame_id
        if reason is None and frame_id and unprefixed(self.params.frame_prefix, frame_id) != self.params.base_frame:
            reason = f'frame {frame_id!r} is not {self._base_frame!r} (no TF lookup here)'
        if reason:
            self._rejected += 1
            self.get_logger().warn(f'cmd_vel (TwistStamped) refused: {reason}', throttle_duration_sec=2.0)
            return
        self._on_twist(msg.twist)

    def _check_cmd_vel_publishers(self) -> None:
        """A publisher of the other type on cmd_vel never reaches us: say so (once per node)."""
        want = 'geometry_msgs/msg/TwistStamped' if self._stamped else 'geometry_msgs/msg/Twist'
        try:
            infos = self.get_publishers_info_by_topic(self._cmd_sub.topic_name)
        except Exception:  # noqa: BLE001 - graph queries fail during shutdown
            return
        wrong = sorted({f'{i.node_namespace.rstrip("/")}/{i.node_name} ({i.topic_type})' for i in infos
                        if i.topic_type != want})
        for who in wrong:
            if who not in self._wrong_type:
                self.get_logger().warn(
                    f'{who} publishes cmd_vel of another type: this node takes {want} '
                    f'(cmd_vel_stamped:={"false" if self._stamped else "true"} takes the other); its commands are not heard')
        self._wrong_type = set(wrong)

    def _on_twist(self, msg: Twist) -> None:
        reason = self.ctl.set_cmd_vel(msg.linear.x, msg.linear.y, msg.angular.z, time.monotonic())
        if reason:
            self._rejected += 1
            self.get_logger().warn(reason, throttle_duration_sec=2.0)

    def _on_body_pose(self, msg: PoseStamped) -> None:
        try:
            pose = body_pose_of(msg.pose)
        except ValueError as exc:
            self.get_logger().warn(f'body_pose ignored: {exc}', throttle_duration_sec=2.0)
            return
        reason = self.ctl.set_body_pose(pose)
        if reason:
            self.get_logger().warn(reason, throttle_duration_sec=2.0)

    # ---- services ----
    def _srv_set_gait(self, request, response):
        name = request.gait.strip()
        reason = _known_gait(name)
        if reason:
            response.success, response.message = False, reason
            return response
        result = self.set_parameters([Parameter('gait', value=name)])[0]
        response.success = bool(result.successful)
        response.message = f'gait {name}' if result.successful else result.reason
        return response

    def _srv_home(self, request, response):
        response.success, response.message = self.ctl.request_home()
        return response

    def _srv_stand(self, request, response):
        self._auto_stand = False
        response.success, response.message = True, self.ctl.request_stand()
        return response

    def _srv_sit(self, request, response):
        self._auto_stand = False
        response.success, response.message = True, self.ctl.request_sit()
        return response

    # ---- the control cycle ----
    def _on_timer(self) -> None:
        now = time.monotonic()
        if self._last_tick is not None:
            self._periods.append(now - self._last_tick)
        self._last_tick = now
        self._check_rival_late(now)
        if not self._start_decided(now):
            return
        if self._resume_sub is not None:             # decided: the driver's pose is not needed again
            self.destroy_subscription(self._resume_sub)
            self._resume_sub = None
        if self._auto_stand and self._ticks > 0:
            self._maybe_stand(now)
        clock = self.get_clock().now()              # the joint targets' stamp
        try:
            out = self.ctl.tick(now, clock.nanoseconds * 1e-9)
        except Exception as exc:  # noqa: BLE001 - a bug in the core must not kill the node
            self._errors += 1
            self.get_logger().error(f'control cycle failed: {exc!r}; joint targets held',
                                    throttle_duration_sec=2.0)
            return
        self._ticks += 1
        self._held += out.held
        self._scaled += out.scale < 1.0
        stamp = clock.to_msg()
        # serialized bytes, prefilled (tigerbug.ros.wire): no message object converted per cycle
        self.pub_joints.publish(self._joint_wire.serialized(stamp, _JOINT_NAMES, joint_positions(out.angles)))
        self.pub_state.publish(self._state_wire.serialized(out, stamp))
        self._publish_odom(out, stamp)
        self._last_out = out

    def _publish_odom(self, out, stamp) -> None:
        # odom and /tf are volatile: a message nobody is matched to reaches no one, so neither it
        # nor the estimate is built (in the walking graph nothing listens; a recorder or rviz that
        # subscribes gets every cycle from its match on); the odometry integrates every cycle
        odom = self.pub_odom.get_subscription_count() > 0
        tf = self.pub_tf is not None and self.pub_tf.get_subscription_count() > 0
        if not (odom or tf):
            self.odometry.advance_from(out)
            return
        est = self.odometry.update_from(out)
        msg = self._odom                             # one message object each, refilled each cycle
        msg.header.stamp = stamp
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = est.x, est.y, est.z
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = est.quaternion
        msg.pose.covariance[:] = est.pose_covariance     # in place: no per-element checks
        t = msg.twist.twist
        t.linear.x, t.linear.y, t.angular.z = est.vx, est.vy, est.wz
        msg.twist.covariance[:] = est.twist_covariance
        if odom:
            self.pub_odom.publish(msg)
        if tf:
            t = self._tf.transforms[0]
            t.header.stamp = stamp
            tr = t.transform.translation
            tr.x, tr.y, tr.z = est.x, est.y, est.z
            q = t.transform.rotation
            q.x, q.y, q.z, q.w = p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w
            self.pub_tf.publish(self._tf)

    def _maybe_stand(self, now: float) -> None:
        if self.pub_joints.get_subscription_count() == 0:
            self._subscriber_since = None
            if not self._waiting_logged:
                self.get_logger().info('resting until something subscribes to joint_targets')
                self._waiting_logged = True
            return
        if self._subscriber_since is None:
            self._subscriber_since = now
        if now - self._subscriber_since >= self.params.startup_hold:
            self._auto_stand = False
            self.get_logger().info(f'standing up over {self.ctl.config.stand_time:g} s')
            self.ctl.request_stand()

    # ---- diagnostics ----
    def timing(self) -> dict:
        p = np.array(self._periods) if self._periods else np.array([1.0 / self._rate])
        jitter = np.abs(p - 1.0 / self._rate)
        return dict(period_mean_ms=float(p.mean() * 1e3), jitter_p99_ms=float(np.percentile(jitter, 99) * 1e3),
                    jitter_max_ms=float(jitter.max() * 1e3), samples=len(self._periods))

    def _report(self):
        t = self.timing()
        out = self._last_out
        self._check_cmd_vel_publishers()
        level, msg = OK, out.state if out is not None else 'starting'
        if self._wrong_type:
            level, msg = WARN, f'{msg}; cmd_vel of another type from {", ".join(sorted(self._wrong_type))}'
        if self._errors:
            level, msg = ERROR, f'{msg}; {self._errors} control cycles failed'
        elif self._held > self._held_reported:
            level, msg = WARN, f'{msg}; {self._held - self._held_reported} cycles held (no reachable pose)'
        elif t['jitter_p99_ms'] > 0.25 * 1e3 / self._rate:
            level, msg = WARN, f'{msg}; timer jitter p99 {t["jitter_p99_ms"]:.2f} ms'
        values = dict(state=out.state if out else '', gait=self.ctl.gait_name, rate_hz=f'{self._rate:g}',
                      cycles=self._ticks, period_mean_ms=f'{t["period_mean_ms"]:.4f}',
                      jitter_p99_ms=f'{t["jitter_p99_ms"]:.4f}', jitter_max_ms=f'{t["jitter_max_ms"]:.4f}',
                      period_samples=t['samples'], held_cycles=self._held, scaled_cycles=self._scaled,
                      rejected_cmd_vel=self._rejected, failed_cycles=self._errors,
                      cmd_vel_type='geometry_msgs/msg/TwistStamped' if self._stamped else 'geometry_msgs/msg/Twist',
                      stability_margin_m=f'{out.stability_margin:.4f}' if out else '',
                      odom_distance_m=f'{self.odometry.distance:.4f}',
                      odom_unobserved_cycles=self.odometry.unobserved_cycles)
        self._held_reported = self._held
        return status('gait_controller', level, msg, **values)


def main(args=None):
    try:
        return run_node(GaitController, args=args)
    except RivalController as exc:
        print(f'gait_controller: refusing to start: {exc}', file=sys.stderr, flush=True)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
