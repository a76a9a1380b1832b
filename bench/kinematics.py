#!/usr/bin/env python3
"""Kinematics benchmark (issue 2): FK + IK cost for all six legs, the differential method's cost,
and the drift it accumulates over a repeated motion (thesis 3.3).

    python bench/kinematics.py            (inside the workspace environment, or with src/ on PYTHONPATH)
"""
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from tigerbug.drift import repeat_closed_form, repeat_differential, step_cycle  # noqa: E402
from tigerbug.kinematics import differential_ik_step, foot_positions, inverse_kinematics  # noqa: E402
from tigerbug.model import TIGERBUG  # noqa: E402


def median_us(fn, repeats=2000, batch=10):
    samples = []
    for _ in range(repeats // batch):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        samples.append((time.perf_counter() - t0) / batch)
    return statistics.median(samples) * 1e6


def main():
    rng = np.random.default_rng(0)
    q = rng.uniform(TIGERBUG.lower_limits, TIGERBUG.upper_limits, (6, 3))
    feet = foot_positions(q)
    fk = median_us(lambda: foot_positions(q))
    ik = median_us(lambda: inverse_kinematics(feet))
    both = median_us(lambda: inverse_kinematics(foot_positions(q)))
    print(f'FK, all six legs (Eq. A2, numpy):           median {fk:7.1f} us')
    print(f'IK, all six legs (closed form + FK check):  median {ik:7.1f} us   (target well under 100 us)')
    print(f'FK + IK, all six legs:                      median {both:7.1f} us')

    moves = step_cycle()
    n = 10_000
    qq = np.zeros(3)
    t0 = time.perf_counter()
    for i in range(n):
        qq = differential_ik_step(1, qq, moves[i % len(moves)])
    dt = time.perf_counter() - t0
    print(f'Differential IK (Eq. 8), 10,000 steps of one leg: {dt * 1e3:7.1f} ms total, {dt / n * 1e6:.1f} us/step')

    cycles = 1000
    diff = repeat_differential(cycles)
    rehome = repeat_differential(cycles, home_every=10)
    closed = repeat_closed_form(cycles)
    print(f'Drift of leg 1 over a repeated closed 24-move path of 5 mm moves ({cycles} repetitions):')
    for k in (1, 10, 100, 1000):
        print(f'  after {k:5d}: differential {diff[k - 1] * 1e3:7.3f} mm | re-homed every 10: '
              f'{rehome[k - 1] * 1e3:7.3f} mm | closed form {closed[k - 1] * 1e3:.2e} mm')
    print(f'  worst: differential {diff.max() * 1e3:.3f} mm (saturates at the joint limits), '
          f're-homed {rehome.max() * 1e3:.3f} mm, closed form {closed.max() * 1e3:.2e} mm')


if __name__ == '__main__':
    main()
