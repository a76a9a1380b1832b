#!/usr/bin/env python3
"""`tigerbug tune` benchmark (issue 14): evaluations per second per core, the wall time of a
30 x 30 PSO study of 250-cycle walks, and whether the tuned set beats the thesis' best set on
held-out seeds.

    python bench/tune.py [--physics mujoco|kinematic] [--terrain flat[,...]] [--walks 6]
                         [--swarm 30] [--iterations 30] [--cycles 250] [--workers N]
                         [--skip-study] [--baseline] [-o DIR]

1. Per core: ``--walks`` walks of ``--cycles`` cycles one after the other in this process, as a
   study's worker runs them: points of the search space drawn at random (seeded), all on the
   study's seed 0, so the worker simulates the rise and hold once and restores it for the others
   (``tigerbug.experiment.runner``); and the thesis' best set on ``--walks`` fresh seeds (each walk
   its own rise, the figure before that cache). Evaluations per second from CPU time (what one
   free core does) and from wall time (what it did now, on this machine as loaded as it is).
2. On every core: walks x workers random points (seed 0, as in a study) in the local process
   pool, wall time.
3. The study: a fresh ``swarm`` x ``iterations`` PSO study (``tigerbug tune``'s default settings
   otherwise; ``--baseline`` adds the random search beside it, as `tigerbug tune` does by
   default), timed from its start to the end of the last iteration, then the held-out comparison
   (thesis' best set, defaults, tuned set on seeds 1000-1004); the study directory keeps the report.

Target: a 30 x 30 PSO study of 250-cycle walks in under 2 minutes on 2 cores. Every figure is
printed with the load average (1 min) before and after it: the machine may be shared.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src'))

from tigerbug.tune.backend import LocalBackend, cpu_count  # noqa: E402
from tigerbug.tune.evaluate import run  # noqa: E402
from tigerbug.tune.report import write_outputs  # noqa: E402
from tigerbug.tune.space import THESIS_BEST, space_named  # noqa: E402
from tigerbug.tune.study import Progress, Study, StudyConfig  # noqa: E402


def load() -> str:
    return f'{os.getloadavg()[0]:.2f}'


def per_core(physics: str, terrain: str, cycles: int, walks: int, rate_hz: float,
             study_like: bool) -> tuple[float, float]:
    """Mean CPU and wall s per walk: ``study_like``: random points of the space on seed 0 (one
    rise, restored); else the thesis' best set on seeds 1..walks (a rise each)."""
    task = {'parameters': {**THESIS_BEST, 'rate_hz': rate_hz}, 'physics': physics, 'terrain': terrain,
            'seed': 0, 'cycles': cycles}
    run({**task, 'cycles': 2, 'seed': 10_000})      # imports, MuJoCo model compiled once
    space = space_named('free')
    draw = space.parametrization(1)
    cpu, wall = [], []
    for i in range(walks):
        if study_like:
            r = run({**task, 'parameters': {**space.parameters(space.point_at(draw.sample().value)), 'rate_hz': rate_hz}})
        else:
            r = run({**task, 'seed': i + 1})
        if r.get('error') and not r['error'].startswith('ValueError: refused'):
            raise SystemExit(f'walk failed: {r["error"]}')
        cpu.append(r['cpu'])
        wall.append(r['wall'])
    return statistics.fmean(cpu), statistics.fmean(wall)


def pool(physics: str, terrain: str, cycles: int, walks: int, workers: int, rate_hz: float) -> float:
    backend = LocalBackend(workers)
    try:
        task = {'parameters': {**THESIS_BEST, 'rate_hz': rate_hz}, 'physics': physics, 'terrain': terrain,
                'seed': 0, 'cycles': cycles}
        # imports and the model compiled in every worker (another seed: the walks' rise is not kept)
        list(backend.as_completed([backend.submit(run, {**task, 'cycles': 2, 'seed': 10_000})
                                   for _ in range(workers)]))
        space = space_named('free')
        draw = space.parametrization(2)
        points = [{**space.parameters(space.point_at(draw.sample().value)), 'rate_hz': rate_hz} for _ in range(walks * workers)]
        t0 = time.perf_counter()
        hs = [backend.submit(run, {**task, 'parameters': p}) for p in points]     # as in a study
        list(backend.as_completed(hs))
        return time.perf_counter() - t0
    finally:
        backend.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--physics', default='mujoco', choices=('mujoco', 'kinematic'))
    ap.add_argument('--terrain', default='flat', help='comma-separated terrains of the study (default flat)')
    ap.add_argument('--walks', type=int, default=6, help='walks per core for the throughput figures')
    ap.add_argument('--swarm', type=int, default=30)
    ap.add_argument('--iterations', type=int, default=30)
    ap.add_argument('--cycles', type=int, default=250)
    ap.add_argument('--workers', type=int, default=None, help='local workers (default: every core)')
    ap.add_argument('--baseline', action='store_true', help='the random-search baseline beside the PSO')
    ap.add_argument('--skip-study', action='store_true', help='only the throughput figures')
    ap.add_argument('-o', '--output', help='study directory (default: a new one under bench/out/)')
    args = ap.parse_args()
    workers = args.workers or cpu_count()
    terrains = [t for t in args.terrain.split(',') if t]
    rate = StudyConfig().rate_hz
    print(f'tigerbug tune benchmark: {args.physics} body, {args.cycles}-cycle walks at {rate:g} Hz, '
          f'{os.cpu_count()} cores ({workers} workers), load average {load()}')

    l0 = load()
    cpu1, wall1 = per_core(args.physics, terrains[0], args.cycles, args.walks, rate, study_like=False)
    cpu, wall = per_core(args.physics, terrains[0], args.cycles, args.walks, rate, study_like=True)
    print(f'1. per core, as in a study (random points, one seed): {1 / cpu:.2f} evaluations/s from CPU '
          f'time ({cpu * 1000:.0f} ms CPU per walk), {1 / wall:.2f} from wall time now '
          f'({wall * 1000:.0f} ms);\n   the thesis set on fresh seeds (a rise each): {1 / cpu1:.2f} '
          f'evaluations/s from CPU time ({cpu1 * 1000:.0f} ms), {1 / wall1:.2f} from wall time '
          f'({wall1 * 1000:.0f} ms); load average {l0} -> {load()}')
    l0 = load()
    t = pool(args.physics, terrains[0], args.cycles, args.walks, workers, rate)
    n = args.walks * workers
    print(f'2. {workers} workers: {n} walks in {t:.1f} s wall = {n / t:.2f} evaluations/s '
          f'({n / t / workers:.2f} per core); load average {l0} -> {load()}')
    budget = args.swarm * args.iterations
    print(f'   a {args.swarm} x {args.iterations} study ({budget} walks) would take {budget * cpu / workers:.0f} s '
          f'on {workers} free cores (CPU time per walk / {workers}), {budget / (n / t):.0f} s at the '
          f'rate measured in 2.')
    if args.skip_study:
        return 0

    if args.output:
        out = Path(args.output)
    else:
        (OUT := Path(__file__).resolve().parent / 'out').mkdir(exist_ok=True)
        out = Path(tempfile.mkdtemp(prefix='tune-study-', dir=OUT))
    config = StudyConfig(swarm=args.swarm, iterations=args.iterations, cycles=args.cycles, physics=args.physics,
                         terrains=terrains, baseline=args.baseline)
    study = Study.create(out, config)
    backend = LocalBackend(workers)
    l0 = load()
    c0 = time.process_time()
    try:
        summary = study.run(backend, Progress(True))
    finally:
        backend.close()
        study.close()
    parent_cpu = time.process_time() - c0
    tuned, held = study.timings['iterations'], study.timings['holdout']
    cpu_walks = [r['result'].get('cpu', 0.0) for r in study.journal.records if r['kind'] == 'tune']
    wall_walks = [r['result'].get('wall', 0.0) for r in study.journal.records if r['kind'] == 'tune']
    label = 'PSO + random-search baseline' if args.baseline else 'PSO'
    print(f'3. {args.swarm} x {args.iterations} {label} study of {args.cycles}-cycle walks on {args.physics} '
          f'({", ".join(terrains)}): {tuned:.1f} s wall for the iterations ({len(cpu_walks)} walks, '
          f'{sum(cpu_walks):.0f} s CPU in the workers = {sum(cpu_walks) / workers:.0f} s on {workers} free '
          f'cores), {held:.1f} s for the held-out comparison; load average {l0} -> {study.timings["load"]:.2f}')
    # where the wall time went: the workers busy (their walks' wall time over workers x the
    # iterations' wall: below 100 % they waited for work), the CPU they got while busy (below
    # 100 % something else ran on the cores), and this process's own CPU (ask/tell, journal)
    print(f'   the workers were busy {100 * sum(wall_walks) / (workers * tuned):.1f} % of the iterations\' wall '
          f'time and got {100 * sum(cpu_walks) / max(1e-9, sum(wall_walks)):.1f} % of a core while busy; '
          f'this process (ask/tell and journal, over the whole study) used {parent_cpu:.1f} s CPU')
    per_walk = sum(cpu_walks) / max(1, len(cpu_walks))
    full = 900 * per_walk / workers
    if (args.swarm, args.iterations, args.cycles) == (30, 30, 250) and not args.baseline:
        print(f'   target < 120 s on 2 cores: {"met" if tuned < 120 else "NOT met"} as measured; CPU-time '
              f'equivalent {full:.0f} s: {"met" if full < 120 else "NOT met"}')
    else:
        print(f'   scaled to a 30 x 30 PSO study of 250-cycle walks: {per_walk * 1000:.0f} ms CPU per walk x 900 / '
              f'{workers} cores = {full * 250 / args.cycles:.0f} s on free cores (target < 120 s: '
              f'{"met" if full * 250 / args.cycles < 120 else "NOT met"})')
    comp = summary['comparison']
    for name in ('thesis', 'defaults', 'tuned', 'random'):
        if name in comp:
            c = comp[name]
            print(f'   {name:8s} held-out {c["fitness"] * 100:6.1f} cm (std {c["std"] * 100:.1f}), falls {c["falls"]}, '
                  f'min margin {c["min_margin"] * 1000:.1f} mm, patterns {",".join(c["patterns"]) or "-"}')
    print(f'   {summary["verdict"]["text"]}')
    extra = {'ran on': backend.description, 'bench': f'{tuned:.1f} s for the iterations, load average {l0}'}
    files = write_outputs(out, config, study.space, summary, extra)
    print(f'   report: {", ".join(str(f) for f in files)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
