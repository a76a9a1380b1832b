"""`tigerbug demo`: the virtual TigerBug walks a small course with the free gait, recorded and reported.

1. Leases a ROS_DOMAIN_ID of its own (``tigerbug.ros.domain.DomainLease``) with localhost-only
   discovery, so it never talks to another robot or another run on this machine.
2. Starts the graph of `tigerbug up --sim --gait free --record BAG` (same supervisor, each node its
   own process; the nodes' output goes to ``<output>/nodes.log``).
3. Once the robot stands, drives the scripted course with ``cmd_vel``: forward, sideways, turn,
   each for a fixed number of algorithm cycles (counted on ``gait_state.cycle``), showing progress.
4. Stops, shuts the graph down cleanly (the recorder last: nothing lost), writes the report of the
   bag (``tigerbug.cli.report``) and prints a short summary: distance, cycles to converge, falls.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .report import convergence_text, report
from .supervisor import StartError, Supervisor, tigerbug_graph


@dataclass(frozen=True)
class Segment:
    label: str
    vx: float           # m/s, base_link
    vy: float           # m/s
    wz: float           # rad/s
    cycles: int         # algorithm cycles (gait_controller rate_hz: 50 per second by default)


# 0.1 m/s at 50 Hz is 2 mm of stance motion per algorithm cycle: fast enough for the free gait to
# settle into the tripod (thesis 5.4; at 1 mm/cycle it settles into a slower periodic pattern).
COURSE = (Segment('forward', 0.1, 0.0, 0.0, 500),
          Segment('sideways', 0.0, 0.1, 0.0, 400),
          Segment('turn', 0.0, 0.0, 0.3, 300))
SHORT_COURSE = (Segment('forward', 0.05, 0.0, 0.0, 150),
                Segment('sideways', 0.0, 0.05, 0.0, 100),
                Segment('turn', 0.0, 0.0, 0.3, 100))

READY_STATES = ('standing', 'walking')


class DemoError(RuntimeError):
    pass


class _Progress:
    def __init__(self, enabled: bool, stream=None):
        self.stream = stream or sys.stdout
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, 'isatty') and self.stream.isatty()
        self._last = 0.0
        self._pending = False
        self._shown = ''

    def line(self, text: str) -> None:
        if self._pending:
            self.stream.write('\n')
            self._pending = False
        self.stream.write(text + '\n')
        self.stream.flush()

    def update(self, text: str, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            if force or now - self._last > 0.1:
                self.stream.write('\r\033[K' + text)
                self.stream.flush()
                self._pending = True
                self._last = now
        elif (force or now - self._last > 2.0) and text != self._shown:
            self.stream.write(text + '\n')
            self.stream.flush()
            self._last = now
            self._shown = text

    def done(self) -> None:
        if self._pending:
            self.stream.write('\n')
            self.stream.flush()
            self._pending = False


class _Driver:
    """The demo's own rclpy node: cmd_vel out, gait_state and odom in."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from tigerbug_msgs.msg import GaitState
        self._rclpy = rclpy
        self.Twist = Twist
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('tigerbug_demo', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.cmd = self.node.create_publisher(Twist, 'cmd_vel', 10)
        self.gait = None
        self.odom = None
        self.gait_count = 0
        self.node.create_subscription(GaitState, 'gait_state', self._on_gait, 50)
        # the virtual robot's exact pose (the leg odometry, `odom`, is in the bag beside it)
        self.node.create_subscription(Odometry, 'ground_truth/odom', self._on_odom, 50)

    def _on_gait(self, msg) -> None:
        self.gait = msg
        self.gait_count += 1

    def _on_odom(self, msg) -> None:
        self.odom = msg

    def spin(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            self.executor.spin_once(timeout_sec=min(left, 0.02))

    def send(self, vx: float = 0.0, vy: float = 0.0, wz: float = 0.0) -> None:
        m = self.Twist()
        m.linear.x, m.linear.y, m.angular.z = float(vx), float(vy), float(wz)
        self.cmd.publish(m)

    def pose(self) -> tuple[float, float, float]:
        if self.odom is None:
            return float('nan'), float('nan'), float('nan')
        p, q = self.odom.pose.pose.position, self.odom.pose.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        return p.x, p.y, yaw

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def run_demo(output: str | Path | None = None, short: bool = False, gait: str = 'free', progress: bool = True,
             course: tuple[Segment, ...] | None = None, ready_timeout: float = 60.0,
             out=None) -> tuple[int, dict | None]:
    """Run the demo; returns (exit status, report summary or None)."""
    from ..ros.domain import DomainLease
    out = out or sys.stdout
    prog = _Progress(progress, out)
    course = course or (SHORT_COURSE if short else COURSE)
    outdir = Path(output) if output else Path.cwd() / time.strftime('tigerbug-demo-%Y%m%d-%H%M%S')
    if outdir.exists() and any(outdir.iterdir()):
        prog.line(f'tigerbug demo: {outdir} exists and is not empty')
        return 1, None
    outdir.mkdir(parents=True, exist_ok=True)
    bag = outdir / 'bag'
    t_start = time.monotonic()

    lease = DomainLease.acquire()
    env = lease.env()
    saved_env = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')}
    os.environ['ROS_DOMAIN_ID'] = env['ROS_DOMAIN_ID']
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
    stop = {'why': None}

    def on_signal(signum, _frame):
        stop['why'] = signal.Signals(signum).name
    handlers = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    log = open(outdir / 'nodes.log', 'w', buffering=1)
    sup = None
    driver = None
    status = 0
    try:
        specs = tigerbug_graph(sim=True, gait=gait, record=str(bag), workdir=str(outdir))
        prog.line(f'tigerbug demo: virtual TigerBug, {gait} gait, ROS_DOMAIN_ID {lease.id} (localhost only); '
                  f'output in {outdir}')
        sup = Supervisor(specs, env=env, out=log, colour=False)
        try:
            sup.start()
        except StartError as exc:
            raise DemoError(f'the graph did not start: {exc} (see {outdir / "nodes.log"})') from exc
        driver = _Driver(lease.id)

        def watch():
            code = sup.poll()
            if code is not None:
                raise DemoError(f'a node stopped for good (see {outdir / "nodes.log"})')
            if stop['why']:
                raise KeyboardInterrupt

        # Wait until the robot stands and every node talks (the recorder subscribed to cmd_vel).
        deadline = time.monotonic() + ready_timeout
        while not (driver.gait is not None and driver.gait.state in READY_STATES and driver.odom is not None
                   and driver.cmd.get_subscription_count() >= 2):
            watch()
            if time.monotonic() > deadline:
                state = driver.gait.state if driver.gait is not None else 'no gait_state'
                raise DemoError(f'the robot was not standing after {ready_timeout:.0f} s ({state}, '
                                f'odom {"yes" if driver.odom else "no"}); see {outdir / "nodes.log"}')
            prog.update(f'starting the nodes ... {time.monotonic() - t_start:4.1f} s', force=False)
            driver.spin(0.05)
        prog.line(f'standing after {time.monotonic() - t_start:.1f} s; walking the course: '
                  + ', '.join(f'{s.label} {s.cycles} cycles' for s in course))
        if driver.gait.gait != gait:
            prog.line(f'tigerbug demo: WARNING: gait_controller walks the {driver.gait.gait or "?"} gait, '
                      f'not {gait} (see {outdir / "nodes.log"})')

        rate_hz = 50.0
        for seg in course:
            first = driver.gait.cycle
            seg_deadline = time.monotonic() + seg.cycles / rate_hz * 4 + 20.0
            done = 0
            while done < seg.cycles:
                watch()
                driver.send(seg.vx, seg.vy, seg.wz)
                driver.spin(0.05)
                done = int(driver.gait.cycle - first)
                x, y, yaw = driver.pose()
                text = (f'{seg.label:9s} {min(done, seg.cycles):4d}/{seg.cycles} cycles | cycle '
                        f'{driver.gait.cycle:5d} | x {x:+.3f} y {y:+.3f} m yaw {math.degrees(yaw):+6.1f} deg'
                        f' | {driver.gait.pattern or "no pattern yet"}')
                prog.update(text)
                if time.monotonic() > seg_deadline:
                    raise DemoError(f'{seg.label}: only {done} of {seg.cycles} cycles in time '
                                    '(is gait_controller running?)')
            prog.update(text, force=True)
            prog.done()
        # Stop walking, let the legs settle, and let the last messages reach the recorder.
        for _ in range(10):
            driver.send()
            driver.spin(0.05)
        prog.done()
    except KeyboardInterrupt:
        prog.done()
        prog.line(f'{stop["why"] or "interrupted"}: stopping the demo')
        status = 130
    except DemoError as exc:
        prog.done()
        prog.line(f'tigerbug demo: {exc}')
        status = 1
    finally:
        if driver is not None:
            driver.close()
        if sup is not None:
            prog.line('stopping the nodes ...')
            clean = sup.shutdown()
            if clean != 0:
                prog.line(f'tigerbug demo: not every node stopped cleanly (see {outdir / "nodes.log"})')
                status = status or 1
        log.close()
        lease.release()
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        for s, h in handlers.items():
            signal.signal(s, h)

    summary = None
    if (bag / 'metadata.yaml').is_file():
        report_dir, summary = report(bag, outdir / 'report')
        conv = summary['convergence']
        falls = 'n/a' if summary['falls'] is None else summary['falls']
        prog.line('')
        prog.line(f'TigerBug demo ({gait} gait, {summary["walking_cycles"]} walking cycles, '
                  f'{time.monotonic() - t_start:.0f} s):')
        prog.line(f'  distance walked   {summary["distance_m"]:.3f} m (net {summary["displacement_m"]:.3f} m, '
                  f'turned {math.degrees(summary["turned_rad"]):.0f} deg)')
        prog.line(f'  convergence       {convergence_text(conv)}')
        prog.line(f'  falls             {falls}')
        drift = summary.get('odometry_drift')
        if drift:
            per = drift['drift_per_m']
            prog.line(f'  leg odometry      {drift["end_error_m"] * 1000:.1f} mm off the ground truth after '
                      f'{drift["distance_m"]:.3f} m' + (f' ({per * 1000:.1f} mm/m)' if per is not None else ''))
        margin = summary['stability_margin_min_m']
        prog.line(f'  stability margin  min {"n/a" if margin is None else f"{margin * 1000:.1f} mm"}')
        prog.line(f'  report            {report_dir / "report.md"}')
        prog.line(f'  bag               {bag}')
    elif status == 0:
        prog.line(f'tigerbug demo: no bag was written at {bag}')
        status = 1
    return status, summary


def main(output: str | None = None, short: bool = False, gait: str = 'free', progress: bool = True) -> int:
    return run_demo(output, short=short, gait=gait, progress=progress)[0]
