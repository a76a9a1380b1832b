#!/usr/bin/env python3
"""Virtual TigerBug benchmark (issues 5 and 11): both body backends side by side in one run.

    python bench/sim.py            (inside the workspace environment, or with src/ on PYTHONPATH)
    python bench/sim.py --quick    (fewer repetitions)
    python bench/sim.py --against REV [--rounds 4]   (MuJoCo: git revision REV and this tree timed
                                                      alternately in child processes)

Each backend (``tigerbug.sim.make_body``: ``kinematic`` and ``mujoco``) is fed the same
precomputed 500-cycle tripod walk at 50 Hz (the joint angles are computed before the timing, so
only ``Body.step`` is timed: forward kinematics, contacts, the MuJoCo physics at its 2 ms step,
support polygon, stability margin, slip) on flat ground, on a 10 deg slope and (MuJoCo only) on a
rubble height field, and the table gives:
  cycles/s wall and CPU (process_time: the figure that means something on a machine busy with
  other work), the real-time factor (simulated seconds per CPU second), and the distance the same
  500-cycle command made on each backend.
Targets: kinematic >= 5,000 cycles/s; MuJoCo on a height field >= 2,500 cycles/s (>= 50x real time
at 50 Hz with a 2 ms physics step, one core). The load average is printed with the figures.

``--against REV``: on a shared machine absolute rates say little, so the cases (the three MuJoCo
ones and the kinematic body on flat ground) of revision REV (``git archive``) and of this tree run
alternately (each first in every other round: the one run first was slower on a loaded machine),
``--rounds`` child processes each, on the same precomputed command: both see the same load.
Printed: the medians, the ratio, the best run of each and their ratio (the least disturbed by the
load), and for a revision with known quiet-machine figures (``QUIET``) the medians' ratio applied
to them.
"""
import argparse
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
from tigerbug.sim import make_body  # noqa: E402

RATE = 50.0
CYCLES = 500
#: cycles/s CPU of the cases on a quiet machine (``--quick``) of the revisions ``--against`` is
#: usually run against: 50e40c4 (before the issue-11 speed-ups; load average 1.9), 10a84f2
#: (before the speed-ups of the gait core's hot paths, 2026-12-22, the lead's quiet-machine run) and
#: a3f9054 (the same bodies as 7e8af63, before the MuJoCo body's list bookkeeping; 2026-12-22, load 1.1)
QUIET = {'50e40c4': {'mujoco flat': 2328, 'mujoco slope': 2929, 'mujoco rubble': 2298, 'kinematic flat': 6360},
         '10a84f2': {'mujoco flat': 2440, 'mujoco slope': 2361, 'mujoco rubble': 1936, 'kinematic flat': 2882},
         'a3f9054': {'mujoco flat': 2971, 'mujoco slope': 2975, 'mujoco rubble': 2282, 'kinematic flat': 5300}}
CASES = [('mujoco', 'flat', {}), ('mujoco', 'slope', {'pitch': math.radians(10)}),
         ('mujoco', 'rubble', {'rms': 0.01, 'feature': 0.05}), ('kinematic', 'flat', {})]
TARGETS = {'mujoco': 2500, 'kinematic': 5000}
_CHILD = '''
import math, sys, time
import numpy as np
from tigerbug.model import STANDING_ANGLES
from tigerbug.sim import make_body
angles = np.load(sys.argv[1])
for physics, terrain, params in eval(sys.argv[2]):
    body = make_body(physics, terrain=terrain, seed=1, **params)
    for _ in range(25):
        body.step(STANDING_ANGLES, 0.02)
    c0 = time.process_time()
    for q in angles:
        body.step(q, 0.02)
    print(len(angles) / (time.process_time() - c0))
'''


def tripod_angles(vx=0.05, cycles=CYCLES, stride=0.04, height=0.03):
    """Joint angles of a simple tripod walk straight ahead (a precomputed input, not timed)."""
    dt = 1.0 / RATE
    home = foot_positions(STANDING_ANGLES)
    feet = home.copy()
    half = max(2, int(round(stride / vx * RATE)))
    start = feet.copy()
    out = []
    for i in range(cycles):
        phase, swinging = (i % half + 1) / half, (i // half) % 2
        if i % half == 0:
            start = feet.copy()
        for k in range(6):
            if k % 2 != swinging:
                feet[k, 0] -= vx * dt
            else:
                target = home[k, :2] + [vx * half * dt / 2, 0.0]
                feet[k, :2] = start[k, :2] + (target - start[k, :2]) * phase
                feet[k, 2] = home[k, 2] + height * math.sin(math.pi * phase)
        out.append(inverse_kinematics(feet).angles.reshape(18))
    return out


def run(physics, terrain, angles, **terrain_params):
    """(cycles/s wall, cycles/s CPU, distance made in the ground plane, falls)."""
    body = make_body(physics, terrain=terrain, seed=1, **terrain_params)
    for _ in range(25):                                  # stand (not timed)
        body.step(STANDING_ANGLES, 1.0 / RATE)
    p0 = body.state.position.copy()
    t0, c0 = time.perf_counter(), time.process_time()
    for q in angles:
        s = body.step(q, 1.0 / RATE)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    moved = body.terrain.to_terrain(s.position - p0)[:2]
    return len(angles) / wall, len(angles) / cpu, float(np.hypot(*moved)), s.falls


def against(rev: str, rounds: int) -> None:
    """The cases (``CASES``) of revision ``rev`` and of this tree, alternately in child processes."""
    import subprocess
    import tempfile
    root = Path(__file__).resolve().parents[1]
    tmp = Path(tempfile.mkdtemp(prefix='tb-bench-sim-'))
    archive = subprocess.run(['git', '-C', str(root), 'archive', rev, 'src/tigerbug'], capture_output=True,
                             check=True).stdout
    subprocess.run(['tar', '-x', '-C', str(tmp)], input=archive, check=True)
    np.save(tmp / 'angles.npy', np.array(tripod_angles()))
    rates: dict[str, list[list[float]]] = {'old': [[] for _ in CASES], 'new': [[] for _ in CASES]}
    l0 = os.getloadavg()[0]
    trees = [('old', tmp / 'src'), ('new', root / 'src')]
    for r in range(rounds):
        for which, tree in (trees if r % 2 == 0 else trees[::-1]):      # either first in turn
            env = {**os.environ, 'PYTHONPATH': str(tree)}
            res = subprocess.run([sys.executable, '-c', _CHILD, str(tmp / 'angles.npy'), repr(CASES)],
                                 env=env, capture_output=True, text=True, check=True)
            for k, line in enumerate(res.stdout.split()):
                rates[which][k].append(float(line))
    print(f'{rev} against this tree, {CYCLES} tripod cycles at {RATE:g} Hz, alternately '
          f'({rounds} child processes each; load average {l0:.2f} -> {os.getloadavg()[0]:.2f}), cycles/s CPU:')
    known = next((v for k, v in QUIET.items() if rev.startswith(k) or k.startswith(rev)), None)
    for k, (physics, terrain, _) in enumerate(CASES):
        mo, mn = statistics.median(rates['old'][k]), statistics.median(rates['new'][k])
        bo, bn = max(rates['old'][k]), max(rates['new'][k])
        case = f'{physics} {terrain}'
        line = (f'  {case:15s} {rev}: {mo:6.0f}   now: {mn:6.0f}   ratio {mn / mo:.2f}   '
                f'(best of each: {bo:6.0f} -> {bn:6.0f}, {bn / bo:.2f})')
        if known is not None:
            quiet = known[case] * mn / mo
            line += (f'  -> on the quiet machine about {quiet:,.0f} cycles/s ({quiet / RATE:.0f}x real time; '
                     f'{rev} there: {known[case]:,}; target {TARGETS[physics]:,})')
        print(line)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='3 repetitions instead of 7')
    ap.add_argument('--against', metavar='REV', help='time the bodies of git revision REV and of this '
                    'tree alternately (see above)')
    ap.add_argument('--rounds', type=int, default=4, help='--against: child processes per tree')
    args = ap.parse_args(argv)
    if args.against:
        against(args.against, args.rounds)
        return
    reps = 3 if args.quick else 7
    angles = tripod_angles()
    commanded = CYCLES / RATE * 0.05
    print(f'load average before: {" ".join(f"{x:.2f}" for x in os.getloadavg())} (on {os.cpu_count()} cores)')
    print(f'the same {CYCLES}-cycle tripod command at {RATE:g} Hz ({commanded:.3f} m commanded), '
          f'median of {reps} runs:')
    print(f'{"backend":10s} {"terrain":22s} {"cycles/s wall":>13s} {"cycles/s CPU":>12s} '
          f'{"x real time":>11s} {"distance":>9s} {"falls":>5s}   target')
    cases = [('kinematic', 'flat', {}, 5000), ('kinematic', 'slope', {'pitch': math.radians(10)}, 5000),
             ('mujoco', 'flat', {}, 2500), ('mujoco', 'slope', {'pitch': math.radians(10)}, 2500),
             ('mujoco', 'rubble', {'rms': 0.01, 'feature': 0.05}, 2500)]
    for physics, terrain, tp, target in cases:
        wall, cpu, dist, falls = [], [], 0.0, 0
        for _ in range(reps):
            w, c, dist, falls = run(physics, terrain, angles, **tp)
            wall.append(w)
            cpu.append(c)
        label = terrain + (' (height field)' if terrain == 'rubble' else ' 10 deg' if terrain == 'slope' else '')
        cpu_med = statistics.median(cpu)
        print(f'{physics:10s} {label:22s} {statistics.median(wall):13.0f} {cpu_med:12.0f} '
              f'{cpu_med / RATE:10.1f}x {dist:8.3f}m {falls:5d}   >= {target} cycles/s CPU '
              f'({"met" if cpu_med >= target else "NOT met"})')
    print(f'load average after:  {" ".join(f"{x:.2f}" for x in os.getloadavg())}')


if __name__ == '__main__':
    main()
