#!/usr/bin/env python3
"""What the robot-side graph's messages alone cost in rclpy (issue 16's node-CPU target).

Starts four bare rclpy processes that exchange exactly the walking graph's traffic -- the same
message types, topics, rates, QoS and executor (``tigerbug.ros.main.run_node``: rclpy's events
executor) as gait_controller, posture_controller, ssc32_driver and the virtual TigerBug, with
callbacks that do no work: take the message, refill a prebuilt one, publish -- and measures each
process's CPU from /proc as bench/nodes.py measures the real nodes. The three robot-side stand-ins'
sum is the floor under bench/nodes.py's total: what remains of it when the gait, posture and
driver code cost nothing.

    python bench/ros_floor.py [--seconds 20] [--rate 50] [--repeat 1] [--add foot_contacts] [--drop gait_state]
                              [--one-process]

``--one-process``: the three robot-side stand-ins as three nodes of one process on one events
executor (what composition would cost), the sim stand-in apart.

Traffic per stand-in (the real node in brackets):
  gait      [gait_controller]     timer at --rate: publish joint_targets (JointState, 18 joints)
                                  and gait_state (GaitState); take body_pose (PoseStamped) and
                                  cmd_vel (Twist, 10 Hz); foot_contacts (FootContacts, sensor QoS)
                                  only with --add foot_contacts (use_foot_contacts:=true)
  posture   [posture_controller]  timer at --rate: publish body_pose; take imu (Imu, sensor QoS),
                                  gait_state
  driver    [ssc32_driver]        take joint_targets (with message info); publish joint_states
                                  (latched) for each
  sim       [virtual_tigerbug]    timer at --rate: publish imu and foot_contacts; and cmd_vel at 10 Hz
                                  (bench/nodes.py's teleop)
"""
from __future__ import annotations

import argparse
import array
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src')]

from nodes import cpu_seconds, print_summary, stop  # noqa: E402  (bench/nodes.py: the same /proc figures)

ROBOT_SIDE = ('gait', 'posture', 'driver')


def make_node(role: str, rate: float, switches: tuple[str, ...] = ()):
    from geometry_msgs.msg import PoseStamped, Twist
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState
    from tigerbug_msgs.msg import FootContacts, GaitState

    from tigerbug.model import JOINT_NAMES
    from tigerbug.ros.subscriptions import subscribe_with_info

    node = Node(f'floor_{role}')
    clock = node.get_clock()

    def ignore(_msg) -> None:           # a callback that only takes the message
        pass
    if role == 'gait':
        js = JointState(name=list(JOINT_NAMES))
        gs = GaitState()
        gs.gait, gs.state, gs.pattern = 'tripod', 'walking', 'tripod'
        gs.leg_mode = [0, 1, 0, 1, 0, 1]
        pub_js = node.create_publisher(JointState, 'joint_targets', 10)
        pub_gs = node.create_publisher(GaitState, 'gait_state', 10)
        n = [0]

        def tick():
            n[0] += 1
            stamp = clock.now().to_msg()
            js.header.stamp = stamp
            js.position = array.array('d', [0.001 * n[0]] * len(JOINT_NAMES))
            pub_js.publish(js)
            gs.header.stamp = stamp
            gs.cycle = n[0]
            gs.restrictedness = [0.5] * 6
            pub_gs.publish(gs)
        node.create_timer(1.0 / rate, tick)
        node.create_subscription(PoseStamped, 'body_pose', ignore, 10)
        if 'foot_contacts' in switches:                  # gait_controller with use_foot_contacts:=true
            node.create_subscription(FootContacts, 'foot_contacts', ignore, qos_profile_sensor_data)
        node.create_subscription(Twist, 'cmd_vel', ignore, 10)
    elif role == 'posture':
        pose = PoseStamped()
        pose.header.frame_id = 'base_link'
        pub = node.create_publisher(PoseStamped, 'body_pose', 10)

        def tick():
            pose.header.stamp = clock.now().to_msg()
            pose.pose.orientation.w = 1.0
            pub.publish(pose)
        node.create_timer(1.0 / rate, tick)
        node.create_subscription(Imu, 'imu', ignore, qos_profile_sensor_data)
        if 'gait_state' not in switches:
            node.create_subscription(GaitState, 'gait_state', ignore, 10)
    elif role == 'driver':
        out = JointState(name=list(JOINT_NAMES))
        pub = node.create_publisher(JointState, 'joint_states', QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))

        def on_targets(msg, info):
            out.header.stamp = clock.now().to_msg()
            out.position = array.array('d', msg.position)
            pub.publish(out)
        subscribe_with_info(node, JointState, 'joint_targets', on_targets, 10)
    elif role == 'sim':
        imu, contacts, twist = Imu(), FootContacts(), Twist()
        imu.header.frame_id = 'base_link'
        twist.linear.x, twist.angular.z = 0.1, 0.2
        pub_imu = node.create_publisher(Imu, 'imu', qos_profile_sensor_data)
        pub_c = node.create_publisher(FootContacts, 'foot_contacts', qos_profile_sensor_data)
        pub_cmd = node.create_publisher(Twist, 'cmd_vel', 10)

        def tick():
            stamp = clock.now().to_msg()
            imu.header.stamp = stamp
            pub_imu.publish(imu)
            contacts.header.stamp = stamp
            contacts.contact = [True] * 6
            contacts.force = [3.0] * 6
            pub_c.publish(contacts)
        node.create_timer(1.0 / rate, tick)
        node.create_timer(0.1, lambda: pub_cmd.publish(twist))
    else:
        raise SystemExit(f'unknown role {role!r}')
    return node


def spin_together(makers) -> int:
    """The nodes of ``makers`` in one process, on one events executor, until SIGINT."""
    import signal

    import rclpy
    from rclpy.experimental import EventsExecutor
    rclpy.init(args=[sys.argv[0]])
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    nodes = [make() for make in makers]
    executor = EventsExecutor()
    for node in nodes:
        executor.add_node(node)
    while not stop:
        executor.spin_once(timeout_sec=0.1)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--rate', type=float, default=50.0)
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--drop', default='', metavar='TOPIC',
                    help='leave this subscription out (gait_state: posture), to see what taking a topic costs')
    ap.add_argument('--add', default='', metavar='TOPIC',
                    help='add this subscription (foot_contacts: gait, as with use_foot_contacts:=true)')
    ap.add_argument('--one-process', action='store_true',
                    help='the three robot-side stand-ins as three nodes of one process on one events '
                         'executor (what composition would cost), the sim stand-in apart')
    ap.add_argument('--role', help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.role:
        switches = tuple(t for t in (args.drop + ',' + args.add).split(',') if t)
        if args.role == 'robot':
            return spin_together([lambda r=r: make_node(r, args.rate, switches) for r in ROBOT_SIDE])
        from tigerbug.ros.main import run_node
        return run_node(lambda: make_node(args.role, args.rate, switches), args=[sys.argv[0]])
    from tigerbug.ros.domain import DomainLease
    lease = DomainLease.acquire()
    env = lease.env()
    without = (f', without {args.drop}' if args.drop else '') + (f', with {args.add}' if args.add else '')
    print(f'message floor of the walking graph: bare rclpy stand-ins at {args.rate:g} Hz (events '
          f'executor{without}), CPU from /proc over {args.seconds:g} s; {os.cpu_count()} CPUs, '
          f'load average {os.getloadavg()[0]:.2f} at start')
    totals = []
    try:
        for i in range(args.repeat):
            procs = {r: subprocess.Popen([sys.executable, __file__, '--role', r, '--rate', str(args.rate),
                                          '--drop', args.drop, '--add', args.add],
                                         env=env, stdin=subprocess.DEVNULL)
                     for r in ('sim', *(('robot',) if args.one_process else ROBOT_SIDE))}
            try:
                time.sleep(5.0)                  # start-up and discovery, outside the window
                c0 = {r: cpu_seconds(p.pid) for r, p in procs.items()}
                load0 = os.getloadavg()[0]
                t0 = time.monotonic()
                time.sleep(args.seconds)
                wall = time.monotonic() - t0
                share = {r: (cpu_seconds(p.pid) - c0[r]) / wall for r, p in procs.items()}
            finally:
                stop(procs.values(), 20.0)
            side = ('robot',) if args.one_process else ROBOT_SIDE
            total = sum(share[r] for r in side)
            totals.append(total)
            parts = '  '.join(f'{r} {100 * share[r]:5.1f} %' for r in side)
            print(f'run {i + 1}: {parts}  = {100 * total:5.1f} % of one core;  [sim {100 * share["sim"]:5.1f} %]  '
                  f'load average {(load0 + os.getloadavg()[0]) / 2:.2f}')
    finally:
        lease.release()
    print_summary('robot-side stand-ins', totals)
    return 0


if __name__ == '__main__':
    sys.exit(main())
