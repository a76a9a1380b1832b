#!/usr/bin/env python3
"""CPU of the robot-side node graph while walking (issue 16).

Starts the graph as `tigerbug up --sim` starts it (gait_controller, posture_controller,
ssc32_driver, and the virtual TigerBug on a pseudo-terminal, each its own process), on a
ROS_DOMAIN_ID of its own with localhost-only discovery; stands it up, walks it with cmd_vel
(0.1 m/s forward, 0.2 rad/s turn, published at 10 Hz by this script) at the gait controller's
rate_hz (50 Hz); then measures each node's CPU time (utime + stime of /proc/<pid>/stat, all its
threads) over ``--seconds`` (20 s) and prints its share of one core, the sum of the three
robot-side nodes (the virtual robot stands in for the hardware and is shown apart), and the load
average. Target: gait_controller + posture_controller + ssc32_driver at most 15 % of one core.

    python bench/nodes.py [--seconds 20] [--repeat 1] [--gait tripod] [--physics kinematic] [--one-process]

``--one-process``: the graph as `tigerbug up --sim --one-process` starts it: the three robot-side
nodes as the nodes of one process (tigerbug_control robot_side: one interpreter, one DDS
participant), each on a thread of its own named after it, beside the virtual TigerBug in its own
process; each node's share is its threads' CPU time (/proc/<pid>/task/<tid>/stat: its executor
thread and the threads it started, e.g. the driver's serial thread), and what no node's thread
does (the process's main thread, DDS) is printed as ``shared``; the total is the process's.

``--physics`` is passed to virtual_tigerbug as its ``physics`` parameter where it has one (the
kinematic body is the one measured here by default). Run inside the workspace environment
(`./bootstrap.sh run python bench/nodes.py`). The machine's other load shows in the figures:
compare runs made under the same conditions, and repeat.
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / 'src'), str(ROOT / 'src' / 'test_support')]

from tigerbug.ros.domain import DomainLease  # noqa: E402
from tigerbug_testing import RosProbe  # noqa: E402

ROBOT_SIDE = ('gait_controller', 'posture_controller', 'ssc32_driver')
OTHERS = ('virtual_tigerbug',)
COMPOSED = 'robot_side'                 # the process of `tigerbug up --one-process`
SHARED = 'shared'                       # its threads that are no node's (main thread, DDS)
TICK = os.sysconf('SC_CLK_TCK')


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process (all its threads), s."""
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def thread_seconds(pid: int) -> dict[str, float]:
    """utime + stime per thread of a process, s, keyed by 'name/tid'."""
    out = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            stat = (task / 'stat').read_text()
        except OSError:
            continue
        name = stat[stat.index('(') + 1:stat.rindex(')')]
        fields = stat.rsplit(')', 1)[1].split()
        out[f'{name}/{task.name}'] = (int(fields[11]) + int(fields[12])) / TICK
    return out


def children(pid: int) -> list[int]:
    out = []
    for task in Path(f'/proc/{pid}/task').iterdir():
        try:
            out += [int(c) for c in (task / 'children').read_text().split()]
        except OSError:
            pass
    return out


def node_pids(supervisor: int) -> dict[str, int]:
    """The graph's node processes, by executable name (the supervisor's children)."""
    found = {}
    for pid in children(supervisor):
        try:
            cmd = Path(f'/proc/{pid}/cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        for name in ROBOT_SIDE + OTHERS + (COMPOSED,):
            if any(Path(c.decode(errors='replace')).name == name for c in cmd[:2]):
                found[name] = pid
    return found


def measure(args, lease, probe, env, states: list) -> dict[str, float]:
    from geometry_msgs.msg import Twist
    tmp = tempfile.mkdtemp(prefix='tb-bench-nodes-')
    cmd = [sys.executable, '-m', 'tigerbug.cli', 'up', '--sim', '--gait', args.gait,
           '--log', os.path.join(tmp, 'log.txt'),
           '-p', f'gait_controller:rate_hz:={args.rate}',
           '-p', f'virtual_tigerbug:physics:={args.physics}'] + (['--one-process'] if args.one_process else [])
    procs = {'tigerbug up': subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL,
                                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)}
    del states[:]
    pub = probe.publisher(Twist, 'cmd_vel')
    cmd_vel = Twist()
    cmd_vel.linear.x, cmd_vel.angular.z = 0.1, 0.2
    try:
        if not probe.wait_for(lambda: states and states[-1].state == 'standing', 120):
            raise SystemExit(f'the graph did not stand up (log: {tmp}/log.txt)')

        def drive(seconds: float) -> None:
            end = time.monotonic() + seconds
            nxt = time.monotonic()
            while time.monotonic() < end:
                if time.monotonic() >= nxt:
                    pub.publish(cmd_vel)
                    nxt += 0.1
                probe.spin_once(0.02)

        drive(3.0)
        if states[-1].state != 'walking':
            raise SystemExit(f'not walking after 3 s of cmd_vel: {states[-1].state}')
        pids = node_pids(procs['tigerbug up'].pid)
        missing = [n for n in ((COMPOSED,) if args.one_process else ROBOT_SIDE) if n not in pids]
        if missing:
            raise SystemExit(f'node processes not found: {missing}')
        n0 = len(states)
        c0 = {n: cpu_seconds(p) for n, p in pids.items()}
        th0 = {n: thread_seconds(p) for n, p in pids.items()}
        t0 = time.monotonic()
        load0 = os.getloadavg()
        drive(args.seconds)
        wall = time.monotonic() - t0
        share = {n: (cpu_seconds(p) - c0[n]) / wall for n, p in pids.items()}
        threads = {}
        for n, p in pids.items():
            th1 = thread_seconds(p)
            threads[n] = sorted(((k, (v - th0[n].get(k, 0.0)) / wall) for k, v in th1.items()),
                                key=lambda kv: -kv[1])
        share['_threads'] = threads
        if args.one_process:
            share.update(node_shares(threads[COMPOSED]))
        walking = sum(s.state == 'walking' for s in states[n0:])
        share['_gait_state_hz'] = (len(states) - n0) / wall
        share['_walking'] = walking / max(1, len(states) - n0)
        share['_load'] = (load0[0] + os.getloadavg()[0]) / 2
        return share
    finally:
        stop(procs.values(), 30.0)


def stop(procs, timeout: float) -> None:
    """SIGINT to every process, then wait for each (killed after ``timeout`` s)."""
    for p in procs:
        p.send_signal(2)
    for p in procs:
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()


def node_shares(threads: list[tuple[str, float]]) -> dict[str, float]:
    """The composed process's threads (('name/tid', share), ...) summed by node: a thread named
    after a node (the first 15 characters, what /proc keeps) is that node's, the rest SHARED."""
    out = dict.fromkeys((*ROBOT_SIDE, SHARED), 0.0)
    for key, share in threads:
        name = key.rsplit('/', 1)[0]
        node = next((n for n in ROBOT_SIDE if n[:15] == name), SHARED)
        out[node] += share
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--gait', default='tripod')
    ap.add_argument('--rate', type=float, default=50.0, help="gait_controller's rate_hz")
    ap.add_argument('--physics', default='kinematic')
    ap.add_argument('--profile', metavar='DIR', help='profile each node\'s spin thread with cProfile '
                    '(TIGERBUG_PROFILE: DIR/<node>.<pid>.prof at its shutdown, start-up included; '
                    'the figures then include the profiler\'s cost)')
    ap.add_argument('--threads', action='store_true', help='also print each node\'s busiest threads')
    ap.add_argument('--one-process', action='store_true', help='`tigerbug up --one-process`: the robot-side '
                    'nodes in one process, each node\'s share from its threads')
    args = ap.parse_args()
    lease = DomainLease.acquire()
    env = lease.env()
    if args.profile:
        env = {**env, 'TIGERBUG_PROFILE': os.path.abspath(args.profile)}
    probe = RosProbe(lease.id, name='bench_nodes')
    print(f'robot-side graph walking ({args.gait}, cmd_vel 0.1 m/s + 0.2 rad/s, gait_controller '
          f'{args.rate:g} Hz, virtual_tigerbug physics {args.physics}), CPU from /proc over '
          f'{args.seconds:g} s; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start')
    from tigerbug_msgs.msg import GaitState
    states = probe.subscribe(GaitState, 'gait_state')      # one subscription for all runs
    totals = []
    try:
        for i in range(args.repeat):
            s = measure(args, lease, probe, env, states)
            side = (*ROBOT_SIDE, SHARED) if args.one_process else ROBOT_SIDE
            total = s[COMPOSED] if args.one_process else sum(s[n] for n in side)
            totals.append(total)
            parts = '  '.join(f'{n} {100 * s[n]:5.1f} %' for n in side)
            other = '  '.join(f'{n} {100 * s[n]:5.1f} %' for n in OTHERS if n in s)
            print(f'run {i + 1}: {parts}  = {100 * total:5.1f} % of one core (target <= 15 %);  '
                  f'[{other}]  gait_state {s["_gait_state_hz"]:.1f}/s, walking {100 * s["_walking"]:.0f} % '
                  f'of cycles, load average {s["_load"]:.2f}')
            if args.threads:
                for n in ((COMPOSED,) if args.one_process else side):
                    busy = ', '.join(f'{k} {100 * v:.1f} %' for k, v in s['_threads'][n][:5] if v > 0)
                    print(f'    {n} threads: {busy}')
    finally:
        probe.close()
        lease.release()
    print_summary('robot-side total', totals)
    return 0


def print_summary(what: str, totals: list[float]) -> None:
    """The runs' min/median/max share of one core (more than one run), and the load after."""
    if len(totals) > 1:
        print(f'{what} over {len(totals)} runs: min {100 * min(totals):.1f} %, '
              f'median {100 * sorted(totals)[len(totals) // 2]:.1f} %, max {100 * max(totals):.1f} %')
    print(f'load average {os.getloadavg()[0]:.2f} after')


if __name__ == '__main__':
    sys.exit(main())
