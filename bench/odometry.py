#!/usr/bin/env python3
"""Leg odometry (issue 15): how far tigerbug.odometry drifts from the body it estimates.

    python bench/odometry.py            (inside the workspace environment, or with src/ on PYTHONPATH)
    python bench/odometry.py --quick    (shorter walks)

The core controller walks each gait for ``--cycles`` cycles at 50 Hz (forward, an arc, sideways)
on both body backends (``tigerbug.sim.make_body``: kinematic, MuJoCo), fed the controller's joint
angles; the leg odometry is fed the controller's output. The table gives the body's distance, the
odometry's position error at the end (mm, and mm per metre walked), its heading error, and the
1-sigma its covariance claims. The load average is printed with the figures.
"""
import argparse
import math
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from tigerbug.controller import Controller, ControllerConfig  # noqa: E402
from tigerbug.odometry import LegOdometry  # noqa: E402
from tigerbug.sim import make_body  # noqa: E402

COMMANDS = {'forward': (0.08, 0.0, 0.0), 'arc': (0.06, 0.0, 0.25), 'sideways': (0.0, 0.06, 0.0)}


def walk(gait, physics, cmd, cycles):
    c = Controller(ControllerConfig(gait=gait, stand_time=0.5))
    body, odo = make_body(physics), LegOdometry(50.0)
    c.request_stand()
    t, s, e = 0.0, None, None
    for i in range(cycles + 50):
        if i >= 50:
            c.set_cmd_vel(*cmd, t)
        out = c.tick(t)
        t += 0.02
        s = body.step(out.angles.ravel(), 0.02)
        e = odo.update_from(out)
    err = math.hypot(e.x - s.position[0], e.y - s.position[1])
    dyaw = math.remainder(e.yaw - s.rpy[2], 2 * math.pi)
    sigma = math.sqrt(e.pose_covariance[0] + e.pose_covariance[7])
    return e.distance, err, dyaw, sigma, s.falls


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--quick', action='store_true')
    ap.add_argument('--cycles', type=int, default=1000)
    args = ap.parse_args()
    cycles = 300 if args.quick else args.cycles
    print(f'leg odometry vs the simulated body, {cycles} cycles at 50 Hz per walk; load average '
          f'{" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    print(f'{"physics":9s} {"gait":7s} {"walk":9s} {"dist m":>7s} {"err mm":>7s} {"mm/m":>6s} '
          f'{"yaw deg":>8s} {"1sig mm":>8s} falls')
    for physics in ('kinematic', 'mujoco'):
        for gait in ('tripod', 'ripple', 'wave', 'free'):
            for name, cmd in COMMANDS.items():
                d, err, dyaw, sigma, falls = walk(gait, physics, cmd, cycles)
                print(f'{physics:9s} {gait:7s} {name:9s} {d:7.3f} {err * 1000:7.1f} '
                      f'{(err / d * 1000 if d > 0.05 else float("nan")):6.1f} {math.degrees(dyaw):8.2f} '
                      f'{sigma * 1000:8.1f} {falls}')
    print(f'load average after: {" ".join(f"{v:.2f}" for v in os.getloadavg())}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
