"""`tigerbug tune`: argument parsing and the run of a study (the work is in tigerbug.tune.study).

    tigerbug tune [-o DIR] [--gait free|fixed] [--optimizer pso|cma|de|random|NAME]
                  [--swarm 30] [--iterations 30] [--cycles 250] [--physics mujoco|kinematic|none]
                  [--terrain NAME[,NAME...]] [--seeds 0] [--holdout-seeds 1000-1004]
                  [--objective distance|speed|margin] [--min-margin M] [--min-distance M]
                  [--hold NAME=VALUE ...] [--no-baseline] [--seed N] [--rate-hz HZ]
                  [--workers N | --scheduler tcp://HOST:8786] [--quiet]
    tigerbug tune --resume DIR [--workers N | --scheduler ...]

Ctrl-C (or SIGTERM) stops a study, keeping every finished walk; ``--resume DIR`` continues it.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time

#: study settings the command line sets (argparse dest -> StudyConfig field)
_SETTINGS = {'gait': 'space', 'optimizer': 'optimizer', 'swarm': 'swarm', 'iterations': 'iterations',
             'cycles': 'cycles', 'physics': 'physics', 'terrain': 'terrains', 'seeds': 'seeds',
             'holdout_seeds': 'holdout_seeds', 'objective': 'objective', 'min_margin': 'min_margin',
             'min_distance': 'min_distance', 'baseline': 'baseline', 'seed': 'seed', 'rate_hz': 'rate_hz',
             'hold': 'hold'}


def seed_list(text: str) -> list[int]:
    """'0', '0,3,7', '1000-1004' or a mix ('0,10-12') -> list of ints."""
    out: list[int] = []
    for part in text.split(','):
        part = part.strip()
        if not part:
            continue
        try:
            if '-' in part:
                a, b = part.split('-', 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                out.extend(range(lo, hi + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f'not a seed list: {text!r} (e.g. 0,1 or 1000-1004)') from None
    if not out:
        raise argparse.ArgumentTypeError('an empty seed list')
    if any(s < 0 for s in out):
        raise argparse.ArgumentTypeError(f'seeds must be >= 0: {text!r}')
    return out


def name_list(text: str) -> list[str]:
    names = [t.strip() for t in text.split(',') if t.strip()]
    if not names:
        raise argparse.ArgumentTypeError('an empty list')
    return names


def held_value(text: str) -> tuple[str, object]:
    """NAME=VALUE of --hold: a number, true/false, or a word (a choice such as ripple)."""
    name, sep, raw = text.partition('=')
    if not sep or not name.strip() or not raw.strip():
        raise argparse.ArgumentTypeError(f'not NAME=VALUE: {text!r}')
    raw = raw.strip()
    value: object
    if raw.lower() in ('true', 'false'):
        value = raw.lower() == 'true'
    else:
        try:
            value = float(raw)
        except ValueError:
            value = raw
    return name.strip(), value


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not an integer: {text!r}') from None
    if v < 1:
        raise argparse.ArgumentTypeError(f'must be at least 1: {v}')
    return v


def _number(text: str) -> float:
    import math
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f'must be finite: {text!r}')
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of `tigerbug tune` (defaults None: a resumed study keeps its own)."""
    where = p.add_mutually_exclusive_group()
    where.add_argument('-o', '--output', metavar='DIR',
                       help='new study directory (default: ./tigerbug-tune-<time>)')
    where.add_argument('--resume', metavar='DIR', help='continue the study in DIR (its saved settings)')
    s = p.add_argument_group('study (saved with it; a resumed study keeps its own)')
    s.add_argument('--gait', choices=('free', 'fixed'),
                   help='what to tune: the free gait (max_restrictedness, step_length, swing_distance, '
                        'foot_height, smoothing and the rule switches free.near_band, free.priority, '
                        'free.swing_pace, free.yield_to_restricted, free.stagger, free.start_in_step, '
                        'free.follow_landing) or a fixed gait (gait = '
                        'duty factor, step_length, stride_length, min_swing_time, foot_height); default free')
    s.add_argument('--optimizer', metavar='NAME',
                   help='pso (default, the thesis\' 6.3.2), cma, de, random, or any nevergrad optimizer name')
    s.add_argument('--swarm', type=_positive, metavar='N', help='candidates per iteration (default 30)')
    s.add_argument('--iterations', type=_positive, metavar='N', help='iterations (default 30)')
    s.add_argument('--cycles', type=_positive, metavar='N', help='algorithm cycles per walk (default 250, Table 3)')
    s.add_argument('--physics', choices=('mujoco', 'kinematic', 'none'),
                   help='body of the virtual TigerBug (default mujoco); none: the gait alone, no body')
    s.add_argument('--terrain', type=name_list, metavar='NAME[,NAME...]',
                   help='terrain(s) every candidate walks, fitness averaged (default flat)')
    s.add_argument('--seeds', type=seed_list, metavar='LIST', help='tuning seeds, e.g. 0,1 (default 0)')
    s.add_argument('--holdout-seeds', type=seed_list, metavar='LIST',
                   help='seeds of the final comparison, never tuned on (default 1000-1004)')
    s.add_argument('--objective', choices=('distance', 'speed', 'margin'),
                   help='distance: forward displacement in the cycles (the thesis\' fitness, default); '
                        'speed: the same per second; margin: the smallest static stability margin')
    s.add_argument('--min-margin', type=_number, metavar='M',
                   help='constraint: smallest static stability margin, m (default 0: statically stable)')
    s.add_argument('--min-distance', type=_number, metavar='M',
                   help='constraint of --objective margin: forward displacement of at least M m (default 0)')
    s.add_argument('--no-baseline', dest='baseline', action='store_false', default=None,
                   help='no random-search baseline of the same budget beside the optimiser')
    s.add_argument('--hold', type=held_value, action='append', metavar='NAME=VALUE',
                   help='hold a searched parameter at VALUE instead (repeatable), e.g. step_length=0.006 to '
                        'tune the gait at the thesis\' pace')
    s.add_argument('--seed', type=int, metavar='N', help='the optimisers\' random seed (default 0)')
    s.add_argument('--rate-hz', type=_number, metavar='HZ',
                   help='algorithm cycles per second of the walks, written to the parameter file (default 20)')
    r = p.add_argument_group('where the walks run (may change on --resume)')
    w = r.add_mutually_exclusive_group()
    w.add_argument('--workers', type=_positive, metavar='N', help='local worker processes (default: every core)')
    w.add_argument('--scheduler', metavar='tcp://HOST:PORT', help='run the walks on this Dask distributed scheduler')
    r.add_argument('--quiet', action='store_true', help='no progress output')


def _config_from(args):
    from .study import StudyConfig
    values = {field: getattr(args, dest) for dest, field in _SETTINGS.items() if getattr(args, dest) is not None}
    if 'hold' in values:
        values['hold'] = dict(values['hold'])
    return StudyConfig(**values), values


def run(args) -> int:
    from .study import install_sigterm

    def fail(message: str) -> int:
        print(f'tigerbug tune: {message}', file=sys.stderr)
        return 1

    previous = install_sigterm()
    try:
        return _run(args, fail)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args, fail) -> int:
    from .backend import make_backend
    from .report import write_outputs
    from .study import Interrupted, Progress, Study, StudyError
    try:
        if args.resume:
            study = Study.open(args.resume)
            _, given = _config_from(args)
            saved = study.config.to_dict()
            differ = [f'{k} (saved {saved[k]!r}, given {v!r})' for k, v in given.items() if saved[k] != v]
            if differ:
                study.close()
                return fail(f'a resumed study keeps its settings; these differ: {"; ".join(differ)}')
        else:
            config, _ = _config_from(args)
            out = args.output or time.strftime('tigerbug-tune-%Y%m%d-%H%M%S')
            study = Study.create(out, config)
    except StudyError as exc:
        return fail(str(exc))
    progress = Progress(enabled=not args.quiet)
    load0 = os.getloadavg()
    t0 = time.monotonic()
    try:
        backend = make_backend(args.workers, args.scheduler)
    except (RuntimeError, ValueError) as exc:
        study.close()
        return fail(str(exc))
    try:
        summary = study.run(backend, progress)
    except (Interrupted, KeyboardInterrupt):
        progress.enabled = True
        progress.line(f'stopped: {len(study.journal)} walks saved in {study.directory}; continue with\n'
                      f'  tigerbug tune --resume {study.directory}')
        return 130
    except StudyError as exc:
        return fail(str(exc))
    finally:
        try:
            backend.close()
        except Exception:           # a Dask scheduler gone away: nothing left to release
            pass
        study.close()
    wall = time.monotonic() - t0
    extra = {'ran on': backend.description,
             'this run': f'{wall:.1f} s wall, {study.walks_run} walks run '
                         f'({study.walks_run / wall if wall > 0 else 0:.2f} walks/s); load average at '
                         f'start {load0[0]:.2f}, at end {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores'}
    files = write_outputs(study.directory, study.config, study.space, summary, extra)
    progress.line(summary['verdict']['text'])
    for f in files:
        progress.line(f'  {f}')
    if summary['comparison'].get('tuned') is None:
        print('tigerbug tune: no candidate was feasible (every one fell, was statically unstable or was '
              'refused): no parameter file written', file=sys.stderr)
        return 1
    return 0


__all__ = ['add_arguments', 'run', 'seed_list', 'name_list']
