#!/usr/bin/env python3
"""Virtual TigerBug core benchmark (issue 5): simulated control cycles per second of
``tigerbug.sim.VirtualBody.step`` (forward kinematics, contacts, rigid fit, support polygon,
stability margin, slip), fed with a precomputed tripod walk so that only the sim is timed.

    python bench/sim.py            (inside the workspace environment, or with src/ on PYTHONPATH)

Target: >= 5,000 simulated cycles per second. Prints wall-clock and CPU-time rates (the CPU
figure is the one that means something on a machine busy with other work; the load average is
printed with them).
"""
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from tigerbug.kinematics import foot_positions, inverse_kinematics  # noqa: E402
from tigerbug.model import STANDING_ANGLES  # noqa: E402
from tigerbug.sim import Ground, VirtualBody  # noqa: E402

RATE = 50.0


def tripod_angles(vx=0.05, wz=0.1, seconds=20.0, stride=0.04, height=0.03):
    """Joint angles of a simple tripod walk (a precomputed input, not part of the timing)."""
    dt = 1.0 / RATE
    home = foot_positions(STANDING_ANGLES)
    feet = home.copy()
    half = max(2, int(round(stride / (vx + abs(wz) * 0.24) * RATE)))
    start = feet.copy()
    c, s = math.cos(wz * dt), math.sin(wz * dt)
    out = []
    for i in range(int(seconds * RATE)):
        phase, swinging = (i % half + 1) / half, (i // half) % 2
        if i % half == 0:
            start = feet.copy()
        for k in range(6):
            if k % 2 != swinging:
                px, py = feet[k, 0] - vx * dt, feet[k, 1]
                feet[k, 0], feet[k, 1] = c * px + s * py, -s * px + c * py
            else:
                target = home[k, :2] + [vx * half * dt / 2, 0.0]
                feet[k, :2] = start[k, :2] + (target - start[k, :2]) * phase
                feet[k, 2] = home[k, 2] + height * math.sin(math.pi * phase)
        out.append(inverse_kinematics(feet).angles.reshape(18))
    return out


def run(angles, ground):
    """(cycles per wall-clock second, cycles per CPU second of this process, last state)."""
    body = VirtualBody(ground=ground)
    t0, c0 = time.perf_counter(), time.process_time()
    for q in angles:
        s = body.step(q, 1.0 / RATE)
    return len(angles) / (time.perf_counter() - t0), len(angles) / (time.process_time() - c0), s


def main():
    angles = tripod_angles()
    print(f'load average before: {" ".join(f"{x:.2f}" for x in os.getloadavg())} (on {os.cpu_count()} cores)')
    for name, ground in (('flat ground', Ground()), ('10 deg slope', Ground(0.0, math.radians(10)))):
        wall, cpu, last = [], [], None
        for _ in range(7):
            w, c, last = run(angles, ground)
            wall.append(w)
            cpu.append(c)
        print(f'VirtualBody.step, tripod walk, {name:13s}: median {statistics.median(wall):7.0f} cycles/s wall, '
              f'{statistics.median(cpu):7.0f} cycles/s CPU, best {max(cpu):7.0f} ({1e6 / max(cpu):5.1f} us/cycle; '
              f'{len(angles)} cycles x 7; walked {np.linalg.norm(last.position[:2]):.3f} m, '
              f'falls {last.falls})   (target >= 5000/s)')
    body = VirtualBody()
    body.step(STANDING_ANGLES.reshape(18), 0.02)
    n = 5000
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        body.step(STANDING_ANGLES.reshape(18), 0.02)
    print(f'VirtualBody.step, standing still:                 {n / (time.perf_counter() - t0):7.0f} cycles/s wall, '
          f'{n / (time.process_time() - c0):7.0f} cycles/s CPU')
    print(f'load average after:  {" ".join(f"{x:.2f}" for x in os.getloadavg())}')


if __name__ == '__main__':
    main()
