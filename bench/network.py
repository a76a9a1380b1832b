#!/usr/bin/env python3
"""cmd_vel -> joint_targets latency across a network link, beside the same on one host (issue 17).

Builds two hosts on a bridged subnet of Linux network namespaces (tigerbug_testing.netns; needs
root or CAP_NET_ADMIN), runs the robot graph with `tigerbug up --sim --physics kinematic` on `robot` (SUBNET
discovery: multicast over the bridge), and commands it from a probe node in a process on
`operator` (across the link) and from one on `robot` itself (one host). The probe publishes
cmd_vel at 20 Hz, stepping forward speed between 0.04 and 0.08 m/s every ``--hold`` s while the
robot walks; one sample per step:

- ``published``: from the send time of the first cmd_vel with the new speed to the header stamp
  of the first joint_targets the gait controller published in reaction (the cycle whose applied
  velocity in gait_state, same stamp, moved toward the new speed). It includes waiting for the
  controller's next tick (0..20 ms at 50 Hz).
- ``back``: to that joint_targets message's arrival at the commanding host (for `operator`, the
  link twice).

Prints p50 / p99 / max in ms for each, with the load average. One machine, one clock: the hosts
are namespaces of the same kernel, so send times and stamps compare directly.

    ./bootstrap.sh run python bench/network.py [--steps 60] [--hold 0.5]
"""
from __future__ import annotations

import argparse
import os
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src'), str(ROOT / 'src' / 'test_support')]

from tigerbug.ros.domain import DomainLease  # noqa: E402
from tigerbug_testing import netns  # noqa: E402

SPEEDS = (0.04, 0.08)
TWIST, GAIT_STATE, JOINTS = 'geometry_msgs/msg/Twist', 'tigerbug_msgs/msg/GaitState', 'sensor_msgs/msg/JointState'


def stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def percentile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


def wait(predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def measure(probe, steps: int, hold: float) -> tuple[list[float], list[float]]:
    """Step the commanded speed ``steps`` times; (published, back) latencies in s."""
    from geometry_msgs.msg import Twist
    probe.subscribe(GAIT_STATE, '/gait_state', depth=5000)
    probe.subscribe(JOINTS, '/joint_targets', depth=5000)
    cmd = Twist()
    cmd.linear.x = SPEEDS[0]
    probe.repeat('/cmd_vel', cmd, 20.0)
    seen = [0]

    def walking() -> bool:       # any message so far (the probe may lag behind on a loaded machine)
        new = probe.take('/gait_state', seen[0])
        seen[0] += len(new)
        return any(m.state == 'walking' and abs(m.vx - SPEEDS[0]) < 1e-6 for _, m in new)
    if not wait(walking, 120):
        last = probe.last('/gait_state')
        raise SystemExit(f'the robot does not walk at {SPEEDS[0]} m/s: last gait_state '
                         f'{(last[1].state, last[1].vx) if last else None}')
    g0, j0, s0 = probe.count('/gait_state'), probe.count('/joint_targets'), len(probe.sent('/cmd_vel'))
    for i in range(steps):
        cmd.linear.x = SPEEDS[(i + 1) % 2]
        probe.repeat('/cmd_vel', cmd)
        time.sleep(hold)
    probe.repeat('/cmd_vel', None)
    t_end = time.time()
    # a probe on a loaded machine may lag behind: wait until it has taken in the last reactions
    wait(lambda: probe.last('/gait_state') and stamp(probe.last('/gait_state')[1]) > t_end + 0.5
         and probe.last('/joint_targets') and stamp(probe.last('/joint_targets')[1]) > t_end + 0.5, 120)
    sent = probe.sent('/cmd_vel', s0)
    gaits = [m for _, m in probe.take('/gait_state', g0)]
    arrivals = {stamp(m): t for t, m in probe.take('/joint_targets', j0)}
    published, back = [], []
    prev = sent[0][1].linear.x
    for t, m in sent:
        if m.linear.x == prev:
            continue
        old, new, prev = prev, m.linear.x, m.linear.x
        towards = [g for g in gaits if stamp(g) >= t and (g.vx - old) * (new - old) > 1e-9]
        if not towards:
            continue
        s = stamp(towards[0])
        published.append(s - t)
        if s in arrivals:
            back.append(arrivals[s] - t)
    return published, back


def line(label: str, values: list[float]) -> str:
    ms = [1000 * v for v in values]
    return (f'  {label:<40} n={len(ms):3d}  p50 {percentile(ms, 0.5):6.1f} ms  p99 {percentile(ms, 0.99):6.1f} ms'
            f'  max {max(ms):6.1f} ms')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--steps', type=int, default=60, help='speed steps per configuration (default 60)')
    ap.add_argument('--hold', type=float, default=0.5, help='s between steps (default 0.5)')
    args = ap.parse_args()
    reason = netns.unavailable_reason()
    if reason:
        print(f'bench/network.py: {reason}', file=sys.stderr)
        return 2
    exe = shutil.which('tigerbug')
    if not exe:
        print('bench/network.py: the tigerbug command is not on PATH (./bootstrap.sh run ...)', file=sys.stderr)
        return 2
    lease = DomainLease.acquire()
    try:
        with netns.Network(('robot', 'operator'), domain_id=lease.id) as net:
            robot, operator = net.hosts['robot'], net.hosts['operator']
            up = robot.start([exe, 'up', '--sim', '--physics', 'kinematic', '--gait', 'tripod'],
                             env=robot.env(), name='up')
            probes = {'one host (robot -> robot)': robot.probe('bench_local'),
                      'across the link (operator -> robot)': operator.probe('bench_remote')}
            load0 = os.getloadavg()
            results = {}
            for label, probe in probes.items():
                results[label] = measure(probe, args.steps, args.hold)
                probe.close()
            load1 = os.getloadavg()
            up.stop(timeout=20)
    finally:
        lease.release()
    print(f'cmd_vel -> joint_targets, gait_controller at 50 Hz, {args.steps} speed steps each '
          f'(load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f} at start, {load1[0]:.2f} at end; '
          f'{os.cpu_count()} cores, shared with whatever else runs)')
    for label, (published, back) in results.items():
        print(label)
        if not published:
            print('  no samples')
            continue
        print(line('to joint_targets published', published))
        if back:
            print(line('to joint_targets at the commanding host', back))
    return 0


if __name__ == '__main__':
    sys.exit(main())
