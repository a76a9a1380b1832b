#!/usr/bin/env python3
"""Gait controller benchmark (issue 3).

1. Core: the median cost of one controller cycle (gait + posture + closed-form IK of the 18
   joints + workspace check), ``tigerbug.controller.Controller.tick`` while walking, per gait;
   also its parts. Target: under 0.5 ms.
2. Node: ``gait_controller`` started exactly as `ros2 run` starts it, at rate_hz 50 while walking;
   the cycles per second it sustains and the period jitter p99 (|period - 20 ms|), measured two
   ways: from the node's own wall-clock timer (time.monotonic() at each callback, reported in its
   diagnostics over the last 1000 periods) and from the header stamps of the joint_targets
   messages received. Target: 50 Hz held, jitter p99 under 1 ms.

    python bench/gait.py [--seconds 20] [--priority 50] [--core-only]

The node is measured twice: with normal scheduling, and with ``realtime_priority:=N`` (SCHED_FIFO
for its control thread, what a robot's computer would use; needs CAP_SYS_NICE).

Run inside the workspace environment (the venv, install/setup.bash and an overlay with
tigerbug_control). The machine's load is printed: other processes on a 2-core machine show up in
the figures.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'test_support'))  # tigerbug_testing

from tigerbug.body import BodyPose  # noqa: E402
from tigerbug.controller import Controller, ControllerConfig  # noqa: E402
from tigerbug.gait import make_gait  # noqa: E402
from tigerbug.gait.base import BodyStep  # noqa: E402
from tigerbug.kinematics import inverse_kinematics  # noqa: E402
from tigerbug.workspace import home_feet  # noqa: E402


def per_call(fn, n):
    """Per-call wall times (s) of n calls: the median is robust against preemption."""
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn()
        out[i] = time.perf_counter() - t0
    return out


#: The medians before issue 16 (the controller split and the cheaper cycle; README, best of four
#: runs on this machine), printed beside today's: the same work per cycle.
BEFORE_US = {'tripod': 311, 'ripple': 320, 'wave': 338, 'tripod + posture': 304}


def core(n: int) -> None:
    print(f'Core (one process, {n} cycles each, per-call perf_counter; median and p90; '
          f'load average {os.getloadavg()[0]:.2f}):')
    for gait, cmd, pose in [('tripod', (0.1, 0.0, 0.2), None), ('ripple', (0.06, 0.02, 0.1), None),
                            ('wave', (0.03, 0.0, 0.1), None),
                            ('tripod', (0.1, 0.0, 0.2), BodyPose(0.01, 0.0, 0.01, 0.08, -0.05, 0.1))]:
        c = Controller(ControllerConfig(gait=gait, stand_time=0.2))
        t = [0.0]
        c.request_stand()
        if pose is not None:
            c.set_body_pose(pose)
        for _ in range(200):
            c.set_cmd_vel(*cmd, t[0])
            c.tick(t[0])
            t[0] += 0.02
        scaled = [0]

        def cycle():
            c.set_cmd_vel(*cmd, t[0])
            out = c.tick(t[0])
            scaled[0] += out.scale < 1.0
            t[0] += 0.02

        dt = per_call(cycle, n)
        case = f'{gait}{" + posture" if pose else ""}'
        label = f'{case}, cmd_vel {cmd}'
        print(f'  controller cycle, {label:45s} median {np.median(dt) * 1e6:6.0f} us  '
              f'(before issue 16: {BEFORE_US[case]} us; target 200 us)  '
              f'p90 {np.percentile(dt, 90) * 1e6:6.0f} us  '
              f'({scaled[0]} of {n} cycles scaled for the workspace)')
    g = make_gait('tripod', home_feet(), np.zeros(6, np.uint8))
    step = BodyStep(0.002, 0.0, 0.004)
    gt = per_call(lambda: g.step(step), n)
    feet = g.feet
    it = per_call(lambda: inverse_kinematics(feet), n)
    print(f'  parts: PeriodicGait.step median {np.median(gt) * 1e6:.0f} us, '
          f'inverse_kinematics (18 joints) median {np.median(it) * 1e6:.0f} us')


#: The same cycles as core(), run in a child process on the tigerbug of a given source tree:
#: prints one line per case, the per-cycle times in us separated by spaces.
_CASES_CODE = """
import sys, time
from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig
n = int(sys.argv[1])
for gait, cmd, pose in [('tripod', (0.1, 0.0, 0.2), None), ('ripple', (0.06, 0.02, 0.1), None),
                        ('wave', (0.03, 0.0, 0.1), None),
                        ('tripod', (0.1, 0.0, 0.2), BodyPose(0.01, 0.0, 0.01, 0.08, -0.05, 0.1))]:
    c = Controller(ControllerConfig(gait=gait, stand_time=0.2))
    t = 0.0
    c.request_stand()
    if pose is not None:
        c.set_body_pose(pose)
    for _ in range(200):
        c.set_cmd_vel(*cmd, t)
        c.tick(t)
        t += 0.02
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        c.set_cmd_vel(*cmd, t)
        c.tick(t)
        out.append(time.perf_counter() - t0)
        t += 0.02
    print(' '.join(f'{x * 1e6:.1f}' for x in out))
"""


def against(rev: str, rounds: int, n: int) -> None:
    """The controller cycle of revision ``rev`` and of this tree timed alternately (``rounds``
    child processes each, ``n`` cycles per case each), so that both see the same load: the
    medians, their ratio, and the ratio applied to the quiet-machine figures before issue 16 (an
    estimate of today's quiet figure only when ``rev`` is the code those figures were measured on,
    8488ea7^: a later ``rev`` does more work per cycle)."""
    import subprocess
    import tempfile
    root = Path(__file__).resolve().parents[1]
    old = tempfile.mkdtemp(prefix='tb-bench-gait-')
    archive = subprocess.run(['git', '-C', str(root), 'archive', rev, 'src/tigerbug'], capture_output=True,
                             check=True).stdout
    subprocess.run(['tar', '-x', '-C', old], input=archive, check=True)
    cases = list(BEFORE_US)
    times: dict[str, list[list[float]]] = {'old': [[] for _ in cases], 'new': [[] for _ in cases]}
    for _ in range(rounds):
        for which, tree in (('old', Path(old) / 'src'), ('new', root / 'src')):
            env = {**os.environ, 'PYTHONPATH': str(tree)}
            res = subprocess.run([sys.executable, '-c', _CASES_CODE, str(n)], env=env, capture_output=True,
                                 text=True, check=True)
            for k, line in enumerate(res.stdout.split('\n')[:len(cases)]):
                times[which][k] += [float(v) for v in line.split()]
    print(f'Controller cycle, {rev} against this tree, timed alternately ({rounds} x {n} cycles per case '
          f'each; load average {os.getloadavg()[0]:.2f}):')
    for k, case in enumerate(cases):
        mo, mn = float(np.median(times['old'][k])), float(np.median(times['new'][k]))
        print(f'  {case:18s} {rev}: median {mo:6.0f} us   now: {mn:6.0f} us   ratio {mn / mo:.2f}  '
              f'(x the quiet figure before issue 16, {BEFORE_US[case]} us: {BEFORE_US[case] * mn / mo:.0f} us, '
              f'a quiet-machine estimate only when {rev} is that code, 8488ea7^; target 200 us)')


def baseline(seconds: float, priority: int = 0) -> None:
    """The machine's own timing noise: a bare Python loop sleeping to 50 Hz deadlines."""
    import subprocess
    code = (
        'import os, time, numpy as np\n'
        f'p = {priority}\n'
        'if p: os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(p))\n'
        f'T, n = 0.02, int({seconds} / 0.02)\n'
        'nxt, ts = time.monotonic() + T, []\n'
        'for _ in range(n):\n'
        '    d = nxt - time.monotonic()\n'
        '    if d > 0: time.sleep(d)\n'
        '    ts.append(time.monotonic()); nxt += T\n'
        'j = abs(np.diff(ts) - T)\n'
        'print(f"{np.percentile(j, 50) * 1e3:.3f} {np.percentile(j, 99) * 1e3:.3f} {j.max() * 1e3:.3f}")\n')
    try:
        out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=seconds + 30)
        p50, p99, mx = out.stdout.split()
    except (subprocess.SubprocessError, ValueError):
        print(f'  baseline (bare sleep loop, priority {priority}): could not run: {out.stderr.strip()[-200:]}')
        return
    print(f'  baseline, a bare Python loop sleeping to 50 Hz deadlines for {seconds:g} s '
          f'({"SCHED_FIFO " + str(priority) if priority else "normal scheduling"}): jitter p50 {p50} ms, '
          f'p99 {p99} ms, max {mx} ms  <- the machine\'s own timing noise')


def node(seconds: float, priority: int = 0) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import JointState
    from tigerbug_msgs.msg import GaitState

    from tigerbug_testing import DomainLease, NodeProcess, RosProbe
    lease = DomainLease.acquire()
    probe = RosProbe(lease.id, name='bench_probe')
    arrivals: list[float] = []
    stamps: list[float] = []

    def on_joints(msg):
        arrivals.append(time.monotonic())
        stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    probe.node.create_subscription(JointState, 'joint_targets', on_joints, 1000)
    states = probe.subscribe(GaitState, 'gait_state', 1000)
    diags = probe.subscribe(DiagnosticArray, 'diagnostics', 100)
    proc = NodeProcess.ros_run('tigerbug_control', 'gait_controller',
                               ['--ros-args', '-p', 'rate_hz:=50', '-p', 'stand_time:=0.5',
                                '-p', 'startup_hold:=0.2', '-p', f'realtime_priority:={priority}'],
                               env=lease.env())
    try:
        if not probe.wait_for(lambda: states and states[-1].state == 'standing', 60):
            raise RuntimeError(f'gait_controller did not stand up:\n{proc.output}')
        pub = probe.publisher(Twist, 'cmd_vel')
        msg = Twist()
        msg.linear.x, msg.angular.z = 0.1, 0.2
        for _ in range(10):                         # settle into the walk
            pub.publish(msg)
            probe.spin_for(0.05)
        del arrivals[:], stamps[:]
        n_diag = len(diags)
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            pub.publish(msg)
            probe.spin_for(0.05)
        probe.wait_for(lambda: len(diags) > n_diag + 1, 5)
        walking = sum(1 for s in states[-100:] if s.state == 'walking')
    finally:
        code = proc.stop()
        probe.close()
        lease.release()
    s = np.array(stamps)
    a = np.array(arrivals)
    ps, pa = np.diff(s), np.diff(a)
    sched = f'realtime_priority:={priority} (SCHED_FIFO)' if priority else 'normal scheduling'
    if priority and 'not permitted' in proc.output:
        sched += ' -- NOT PERMITTED, ran with normal scheduling'
    print(f'Node (gait_controller at rate_hz 50, {sched}; walking: {walking} of the last 100 '
          f'gait_states; {seconds:g} s; exit code {code}):')
    print(f'  joint_targets received: {len(s)} messages, {(len(s) - 1) / (s[-1] - s[0]):.2f} cycles/s '
          f'(from header stamps)')
    print(f'  period from header stamps:   mean {ps.mean() * 1e3:.3f} ms, jitter |T - 20 ms| '
          f'p50 {np.percentile(abs(ps - 0.02), 50) * 1e3:.3f} ms, p99 {np.percentile(abs(ps - 0.02), 99) * 1e3:.3f} ms, '
          f'max {abs(ps - 0.02).max() * 1e3:.3f} ms')
    print(f'  period from arrival times (probe, after DDS): p99 jitter '
          f'{np.percentile(abs(pa - 0.02), 99) * 1e3:.3f} ms')
    st = [x for d in diags for x in d.status if x.name == 'gait_controller']
    if st:
        kv = {k.key: k.value for k in st[-1].values}
        print(f'  node\'s own timer (time.monotonic at each callback, last {kv.get("period_samples")} periods, '
              f'from its diagnostics): mean {float(kv["period_mean_ms"]):.3f} ms, '
              f'jitter p99 {float(kv["jitter_p99_ms"]):.3f} ms, max {float(kv["jitter_max_ms"]):.3f} ms '
              f'(target p99 < 1 ms)')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=20.0, help='node measurement time')
    ap.add_argument('--cycles', type=int, default=5000, help='core cycles per case')
    ap.add_argument('--core-only', action='store_true')
    ap.add_argument('--priority', type=int, default=50,
                    help='also measure the node with realtime_priority:=N (0: skip)')
    ap.add_argument('--against', metavar='REV', help='time the controller cycle of git revision REV '
                    'and of this tree alternately (e.g. 8488ea7^, the code before issue 16) and exit')
    ap.add_argument('--rounds', type=int, default=4, help='--against: child processes per tree')
    args = ap.parse_args()
    print(f'load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} on {os.cpu_count()} CPUs')
    if args.against:
        against(args.against, args.rounds, max(200, args.cycles // args.rounds))
        return
    core(args.cycles)
    if not args.core_only:
        node(args.seconds)
        baseline(args.seconds)
        if args.priority:
            node(args.seconds, args.priority)
            baseline(args.seconds, args.priority)
    print(f'load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} after')


if __name__ == '__main__':
    main()
