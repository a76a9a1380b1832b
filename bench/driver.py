#!/usr/bin/env python3
"""ssc32_driver end-to-end benchmark (issue 4): JointState published -> last byte on the serial line.

    source install/setup.bash   # (or your overlay), then:
    python bench/driver.py [--seconds 6] [--baud 115200] [--readback-hz 2]

It runs the installed `ssc32_driver` node (as `ros2 run` would) on a leased ROS domain, writing to
the SSC-32 emulator's pseudo-terminal in this process, and publishes `joint_targets` from here.

A pty moves bytes instantly, so the emulator simulates the serial line (``pace=True``): every byte
it reads "arrives" 10 bits (8N1) after the previous one at the configured baud rate, and a command
line is logged with the arrival time of its CR. Latency = that time - the time just before
publish() (both time.monotonic(), same process). It includes DDS, the driver's thread, the pty,
and the line's own wire time; "host" = latency minus the wire time of that line.

Scenarios:
  1 servo @ 50 Hz     one servo changes per message (a ~12-byte line, ~1 ms on the wire)
  18 servos @ 50 Hz   all 18 change (a 140-byte line, 12.2 ms at 115200): the controller's case
  18 servos @ 200 Hz  targets faster than the line carries: the sustained group-move rate
  18 servos @ 50 Hz, no wire simulation (pace off): the software path alone

Targets: p99 < 5 ms; sustained rate >= 90 % of min(line limit, 50 Hz servo frame), where the line
limit = (baud / 10) / bytes per group.
"""
from __future__ import annotations

import argparse
import bisect
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'test_support'))  # tigerbug_testing

from tigerbug.model import JOINT_NAMES  # noqa: E402
from tigerbug.ssc32 import protocol as p  # noqa: E402
from tigerbug.ssc32.calibration import Calibration  # noqa: E402
from tigerbug.ssc32.emulator import Ssc32Emulator  # noqa: E402
from tigerbug_testing import DomainLease, NodeProcess, RosProbe  # noqa: E402

CAL = Calibration.default()
CENTRES = {n: CAL.joint(n).centre_us for n in JOINT_NAMES}
K = 286.48


def pct(values, q):
    v = sorted(values)
    if not v:
        return float('nan')
    i = min(len(v) - 1, max(0, int(round(q / 100 * (len(v) - 1)))))
    return v[i]


def cpu_seconds(pid: int) -> float:
    with open(f'/proc/{pid}/stat') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def scheduler_baseline(seconds: float = 1.0) -> tuple[float, float, float]:
    """How late this machine wakes a sleeping thread (sleep 2 ms): p50, p99, max in ms. Any
    thread hand-off in the measured path (DDS, driver thread, pty, emulator) pays this too."""
    over = []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        t = time.monotonic()
        time.sleep(0.002)
        over.append(time.monotonic() - t - 0.002)
    return pct(over, 50) * 1e3, pct(over, 99) * 1e3, max(over) * 1e3


ECHO = """
import time, rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node('bench_echo')
pub = node.create_publisher(JointState, 'bench_pong', 10)
def on_ping(m):
    m.velocity = [time.monotonic()]
    pub.publish(m)
node.create_subscription(JointState, 'bench_ping', on_ping, 10)
try:
    rclpy.spin(node)
except BaseException:
    pass
"""


def dds_baseline(probe, env, n: int = 300, rate_hz: float = 50.0):
    """rclpy publish -> rclpy callback in another process (no driver): p50, p99, max in ms."""
    from sensor_msgs.msg import JointState
    echo = NodeProcess([sys.executable, '-c', ECHO], env=env, name='bench_echo')
    try:
        got = probe.subscribe(JointState, 'bench_pong')
        pub = probe.publisher(JointState, 'bench_ping')
        if not probe.wait_for(lambda: pub.get_subscription_count() > 0 and
                              probe.node.count_publishers('bench_pong') > 0, 30):
            return float('nan'), float('nan'), float('nan')
        probe.spin_for(0.5)
        lat = []
        for _ in range(n):
            k = len(got)
            pub.publish(JointState(name=['t'], position=[time.monotonic()]))
            if probe.wait_for(lambda: len(got) > k, 1.0):
                lat.append(got[-1].velocity[0] - got[-1].position[0])
            time.sleep(1.0 / rate_hz)
        return pct(lat, 50) * 1e3, pct(lat, 99) * 1e3, max(lat) * 1e3
    finally:
        echo.stop()


def cpu_pressure() -> str:
    try:
        with open('/proc/pressure/cpu') as f:
            return f.readline().split()[1]           # 'avg10=..'
    except OSError:
        return 'n/a'


def run(probe, pub, emu, names, rate_hz, seconds, node_pid):
    """Publish targets; message k moves every servo in ``names`` to centre + d_k, d_k unique
    within the run's window. Returns the statistics."""
    from sensor_msgs.msg import JointState
    n_msgs = int(rate_hz * seconds)
    d_of = [(k % 181) - 90 for k in range(n_msgs)]          # -90..90 us: inside every limit
    t_pub = []
    line0 = emu.line_count
    cpu0, wall0 = cpu_seconds(node_pid), time.monotonic()
    t_next = time.monotonic() + 0.05
    for k in range(n_msgs):
        delay = t_next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        t_next += 1.0 / rate_hz
        angles = [d_of[k] / K] * len(names)
        msg = JointState(name=list(names), position=angles)
        t_pub.append(time.monotonic())
        pub.publish(msg)
    time.sleep(0.3)
    cpu = cpu_seconds(node_pid) - cpu0
    wall = time.monotonic() - wall0
    lines = [(t, line) for t, line in emu.lines(line0) if line.startswith(b'#')]
    # Match each line to the message whose target it carries: the newest message published before
    # the line arrived whose d_k equals the line's pulse offset on the first joint (d_k repeats
    # only every 181 messages, far longer than any latency here).
    ch = CAL.channel(names[0])
    lat, host, sizes, times = [], [], [], []
    for t_line, line in lines:
        pulses, _ = p.parse_group_move(line)
        if ch not in pulses:
            continue
        d = pulses[ch] - CENTRES[names[0]]
        j = bisect.bisect_right(t_pub, t_line) - 1
        while j >= 0 and d_of[j] != d:
            j -= 1
        if j < 0:
            continue
        wire = p.wire_time(len(line), emu.baud) if emu.pace else 0.0
        lat.append(t_line - t_pub[j])
        host.append(t_line - t_pub[j] - wire)
        sizes.append(len(line))
        times.append(t_line)
    used = len(times)
    span = (times[-1] - times[0]) if len(times) > 1 else float('nan')
    return {
        'published': n_msgs, 'groups': used, 'superseded': n_msgs - used,
        'rate_hz': (len(times) - 1) / span if len(times) > 1 else 0.0,
        'bytes': statistics.mean(sizes) if sizes else 0,
        'p50': pct(lat, 50) * 1e3, 'p99': pct(lat, 99) * 1e3, 'max': max(lat) * 1e3 if lat else 0,
        'host_p50': pct(host, 50) * 1e3, 'host_p99': pct(host, 99) * 1e3,
        'cpu': cpu / wall,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=6.0, help='seconds per scenario')
    ap.add_argument('--baud', type=int, default=115200)
    ap.add_argument('--readback-hz', type=float, default=2.0, help="the driver's readback_hz")
    args = ap.parse_args()

    from sensor_msgs.msg import JointState
    lease = DomainLease.acquire()
    tmp = tempfile.mkdtemp(prefix='tb-bench-driver-')
    link = os.path.join(tmp, 'ssc32')
    emu = Ssc32Emulator(link_path=link, baud=args.baud, pace=True).start()
    node = NodeProcess.ros_run('tigerbug_driver', 'ssc32_driver', [
        '--ros-args', '-p', f'port:={link}', '-p', f'baud:={args.baud}',
        '-p', f'readback_hz:={args.readback_hz}'], env=lease.env())
    probe = RosProbe(lease.id, name='bench_driver')
    try:
        node.wait_for_output('connected to', 30)
        pub = probe.publisher(JointState, 'joint_targets')
        if not probe.wait_for(lambda: pub.get_subscription_count() > 0, 30):
            raise SystemExit('the driver never subscribed to joint_targets')
        pub.publish(JointState(name=list(JOINT_NAMES), position=[0.0] * 18))   # first move, no T
        time.sleep(0.5)
        full = p.group_move({CAL.channel(n): 1500 for n in JOINT_NAMES}, time_ms=20)
        line_limit = (args.baud / 10) / len(full)
        target_rate = 0.9 * min(line_limit, 50.0)
        print(f'ssc32_driver bench: {args.baud} baud (simulated 8N1 line), readback_hz={args.readback_hz}, '
              f'{args.seconds:g} s per scenario, load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs')
        b50, b99, bmax = scheduler_baseline()
        print(f'scheduler baseline (sleep 2 ms overshoot): p50 {b50:.2f} ms, p99 {b99:.2f} ms, '
              f'max {bmax:.2f} ms; CPU pressure {cpu_pressure()}')
        d50, d99, dmax = dds_baseline(probe, lease.env())
        print(f'DDS baseline (publish -> rclpy callback in another process, no driver): p50 {d50:.2f} ms, '
              f'p99 {d99:.2f} ms, max {dmax:.2f} ms')
        print(f'18-servo group: {len(full)} bytes = {p.wire_time(len(full), args.baud) * 1e3:.2f} ms '
              f'-> line limit {line_limit:.1f} groups/s; servo frame 50 Hz; rate target >= {target_rate:.1f}/s')
        print()
        hdr = (f'{"scenario":34s} {"pub":>5s} {"sent":>5s} {"rate/s":>7s} {"bytes":>5s} '
               f'{"p50 ms":>7s} {"p99 ms":>7s} {"max ms":>7s} {"host p50":>8s} {"host p99":>8s} {"cpu":>5s}')
        print(hdr)
        print('-' * len(hdr))
        results = {}
        scenarios = [
            ('1 servo @ 50 Hz', ['leg1_hip'], 50.0, True),
            ('18 servos @ 50 Hz', list(JOINT_NAMES), 50.0, True),
            ('18 servos @ 200 Hz (flood)', list(JOINT_NAMES), 200.0, True),
            ('18 servos @ 50 Hz, no wire sim', list(JOINT_NAMES), 50.0, False),
        ]
        for label, names, rate, pace in scenarios:
            emu.pace = pace
            time.sleep(0.2)
            r = run(probe, pub, emu, names, rate, args.seconds, node.proc.pid)
            results[label] = r
            print(f'{label:34s} {r["published"]:5d} {r["groups"]:5d} {r["rate_hz"]:7.1f} {r["bytes"]:5.0f} '
                  f'{r["p50"]:7.2f} {r["p99"]:7.2f} {r["max"]:7.2f} {r["host_p50"]:8.2f} {r["host_p99"]:8.2f} '
                  f'{100 * r["cpu"]:4.0f}%')
        print()
        flood = results['18 servos @ 200 Hz (flood)']
        ctrl = results['18 servos @ 50 Hz']
        print(f'sustained rate (flood): {flood["rate_hz"]:.1f} groups/s = {100 * flood["rate_hz"] / line_limit:.0f} % '
              f'of the line limit {line_limit:.1f}/s; target >= {target_rate:.1f}/s: '
              f'{"PASS" if flood["rate_hz"] >= target_rate else "FAIL"}')
        print(f'controller case (18 @ 50 Hz): {ctrl["rate_hz"]:.1f} groups/s, '
              f'{ctrl["superseded"]} of {ctrl["published"]} targets superseded before they were sent')
        for label in ('1 servo @ 50 Hz', '18 servos @ 50 Hz', '18 servos @ 50 Hz, no wire sim'):
            r = results[label]
            ok = r['host_p99'] < 5.0
            print(f'p99 {label}: {r["p99"]:.2f} ms end-to-end, {r["host_p99"]:.2f} ms without the line\'s '
                  f'wire time; host p99 < 5 ms: {"PASS" if ok else "FAIL"}')
        print('("host" = end-to-end minus the wire time of the line itself: the part the driver controls; '
              'a 140-byte group alone takes 12.2 ms on a 115200 line)')
    finally:
        probe.close()
        node.stop()
        emu.stop()
        lease.release()
        try:
            os.rmdir(tmp)
        except OSError:
            pass
    return 0


if __name__ == '__main__':
    sys.exit(main())
