"""`tigerbug course`: the terrain course (issue 12) on the MuJoCo TigerBug, written as a report.

    tigerbug course [-o DIR] [--workers N] [--seeds 10] [--distance 2.0] [--terrains LIST]
                    [--gaits LIST] [--quick]

Every gait of ``tigerbug.experiment.course.GAITS`` over every terrain of ``TERRAINS`` (random ones
with ``--seeds`` seeds), each walk one ``run_walk`` in a pool of ``--workers`` processes. Writes
DIR/report.md (the table per terrain x gait: success, falls, stalls, distance per cycle, margins,
slip, the pattern settled into; the free gait's convergence against Fielding's 5.4.2), DIR/results.json
(every walk, the command, the load average, wall and CPU time) and DIR/gait_<terrain>.png (the free
gait's gait diagram on each terrain, seed 0). Prints the wall time and the load average.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from ..experiment import course as C
from .tables import load_average as _load, md_table, output_directory, pyplot, save_figure

QUICK_TERRAINS = ('flat', 'step20')
QUICK_GAITS = ('tripod', 'free')
QUICK_DISTANCE = 0.8


def _mm(x: Any, fmt: str = '.1f') -> str:
    return 'n/a' if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x * 1000, fmt)


def run(terrains: list[str], gaits: list[str], seeds: int, distance: float, workers: int,
        command: str, walk_on: bool = False) -> dict:
    ts = [C.terrain_by_name(t) for t in terrains]
    gs = [C.gait_by_name(g) for g in gaits]
    load0 = _load()
    t0 = time.perf_counter()
    res = C.run_course(ts, gs, seeds=seeds, distance=distance, workers=workers, walk_on=walk_on)
    res.update(command=command, load_before=load0, load_after=_load(),
               total_wall_time=time.perf_counter() - t0)
    return res


def write(res: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / 'results.json']
    (out / 'results.json').write_text(json.dumps(res, indent=1, default=_json))
    plt = pyplot()
    for t in res['terrains']:
        p = _diagram(res, t, out / f"gait_{t['name']}.png", plt)
        if p is not None:
            files.append(p)
    (out / 'report.md').write_text('\n'.join(report_md(res)) + '\n')
    files.append(out / 'report.md')
    return files


def report_md(res: dict) -> list[str]:
    labels = {t['name']: t['label'] for t in res['terrains']}
    glabels = {g['name']: g['label'] for g in res['gaits']}
    md = ['# TigerBug: the terrain course (issue 12)', '',
          f"`{res['command']}`: MuJoCo body; {res['distance']:g} m straight ahead (+x) per walk, random "
          f"terrains with {res['seeds']} seed(s); {len(res['walks'])} walks in {res['workers']} worker "
          f"process(es): wall time {res['wall_time']:.1f} s (CPU {res['cpu_time']:.1f} s); load average "
          f"(1, 5, 15 min) before {res['load_before']}, after {res['load_after']}.", '',
          'Each walk rises from the resting pose, stands 0.5 s, then walks at the gait\'s speed (the gait '
          'controller\'s defaults at 20 Hz: `step_length` a cycle, capped at what the gait\'s swings keep up '
          'with) until it has crossed the distance, falls (the walk ends at its first fall: `falls` counts '
          'walks that fell) or has walked twice the cycles the crossing needs (a stall). A **fall** '
          "(`tigerbug.sim.mujoco_body`): the centre of mass outside the feet in contact with a tilt of more "
          "than `fall_angle` (3 deg) off the last supported attitude. "
          + ('With `--walk-on` the walks go on past their falls to their first **tip-over** (the body, '
             'having stood, comes down on its plate -- after a fall or striking the ground as it walks --, '
             'tilts past 60 deg, or after a fall does not stand on three or more feet again within '
             '`tipover_s`, 1 s; a walk ends once it has had both): success, falls, stalls, reached and the '
             'columns after them are those of the walk up to its first fall, as if it had ended there (the '
             'same figures as without `--walk-on`); the last three columns are the tip-over rule: walks '
             'that tipped over, walks that crossed without tipping over, how far the walks got (mean). '
             if res.get('walk_on') else '') +
          'Success: crossed without a fall. Reached: how far ahead the walks ended (mean). Per cycle: distance / cycles walked. Margin: the least static '
          'stability margin (4.2.2) of the commanded stance feet; measured: the 5th percentile over the '
          "walk of the margin of the body's centre of mass over the feet really in contact (the worst walk). "
          'Slip: the stance feet\'s slide, all six feet, per metre walked. Pattern: what the legs settled into '
          'by the 5.4.1 rule (repeated 4 times in a row at the end of the walk); none: no gait repeated 4 '
          'times (the walk ended first, or the legs did not settle). Every walk is levelled from the body\'s '
          'measured attitude as posture_controller levels it in the node graph (`run_walk(level=True)`).', '']
    rows = []
    walk_on = bool(res.get('walk_on'))
    for r in res['table']:
        if not r['run']:
            rows.append([labels[r['terrain']], glabels[r['gait']], '-', r['note'], *[''] * (11 if walk_on else 8)])
            continue
        rows.append([labels[r['terrain']], glabels[r['gait']], r['walks'], f"{r['success'] * 100:.0f} %",
                     r['falls'], r['stalls'], f"{r['mean_x']:.2f} m", _mm(r['per_cycle'], '.2f'),
                     f"{_mm(r['min_margin'])} mm", f"{_mm(r['body_margin_p5'])} mm", _mm(r['slip_per_m'], '.0f'),
                     ', '.join(f'{k} {v}' for k, v in r['patterns'].items()),
                     *([r['tipovers'], f"{r['success_tipover'] * 100:.0f} %", f"{r['mean_x_end']:.2f} m"]
                       if walk_on else [])])
    md += md_table(['terrain', 'gait', 'walks', 'success', 'falls', 'stalls', 'reached', 'mm / cycle',
                    'margin, commanded', 'margin p5, measured', 'slip mm/m', 'pattern',
                    *(['tip-overs', 'success, tip-over rule', 'reached, tip-over rule'] if walk_on else [])],
                   rows)
    md += [''] + convergence_md(res, labels)
    pngs = [t['name'] for t in res['terrains']
            if any(w['gait'] == 'free' and w['terrain'] == t['name'] for w in res['walks'])]
    if pngs:
        md += ['## Gait diagrams (the free gait, seed 0)', '']
        md += [f"![{labels[n]}](gait_{n}.png)" for n in pngs]
    return md


def convergence_md(res: dict, labels: dict) -> list[str]:
    conv = res['convergence']
    if not any(conv.values()):
        return []
    glabels = {g['name']: g['label'] for g in res['gaits']}
    md = ['## Does the free gait converge to a wave gait on rough ground? (Fielding, thesis 5.4.2)', '',
          'Fielding found the free gait converging to a tripod on flat ground and to a wave gait on rough '
          'ground. Per terrain, the patterns the free gait settled into, and in how many walks its legs\' '
          'modes were exactly those of its walk on flat ground over the cycles both lasted:', '']
    for gait, rows in conv.items():
        if not rows:
            continue
        md += [f'### {glabels[gait]}', '']
        md += md_table(['terrain', 'walks', 'patterns', 'modes as on flat', 'mean cycles walked'],
                       [[labels[c['terrain']], c['walks'], ', '.join(f'{k} {v}' for k, v in c['patterns'].items()),
                         '-' if c['same_modes_as_flat'] is None else f"{c['same_modes_as_flat']}/{c['walks']}",
                         f"{c['mean_cycles']:.0f}"] for c in rows])
        rough = [c for c in rows if c['terrain'] != 'flat']
        waves = sum(c['patterns'].get('wave', 0) for c in rough)
        walks = sum(c['walks'] for c in rough)
        same = sum(c['same_modes_as_flat'] or 0 for c in rough)
        md += ['', f"On the {len(rough)} other terrains it settled into a wave in {waves} of {walks} "
               f"walks; its modes were those of flat ground in {same} of {walks}."]
        if waves == 0 and walks and same == walks:
            md.append('So it does **not** converge to a wave gait here: its modes do not depend on the ground '
                      '(without foot contact the free gait is open loop -- its restrictedness, Eq. 13, is that '
                      'of the commanded joint angles, which the ground does not change), so it walks exactly '
                      'the gait it walks on flat ground (it settles into the tripod) until the body falls; a '
                      'walk that ends in a fall before the tripod has repeated four times counts as none. A '
                      'terrain can change the gait only through an input that senses it (foot contact, '
                      '6.2.2 #3).')
        elif waves == 0:
            md.append('It does **not** converge to a wave gait here; where its modes differ from flat '
                      'ground, the ground changed them through the foot contacts.')
        md.append('')
    return md


def _diagram(res: dict, terrain: dict, path: Path, plt) -> Path | None:
    walks = [w for w in res['walks'] if w['terrain'] == terrain['name'] and w['gait'].startswith('free')
             and w['seed'] == 0]
    if not walks:
        return None
    fig, axes = plt.subplots(len(walks), 1, figsize=(11, 1.2 + 1.6 * len(walks)), squeeze=False)
    for ax, w in zip(axes[:, 0], walks):
        modes = w['modes']
        for leg in range(6):
            runs, start = [], None
            for i, m in enumerate(modes):
                if m[leg] and start is None:
                    start = i
                elif not m[leg] and start is not None:
                    runs.append((start, i - start))
                    start = None
            if start is not None:
                runs.append((start, len(modes) - start))
            ax.broken_barh(runs, (leg + 0.6, 0.8), color='k')
        ax.set_yticks(range(1, 7))
        ax.set_yticklabels([f'leg {k}' for k in range(1, 7)], fontsize=7)
        ax.set_ylim(0.4, 6.6)
        ax.invert_yaxis()
        ax.set_xlim(0, max(1, len(modes)))
        end = 'crossed' if w['success'] else ('fell' if w['falls'] else 'stalled')
        ax.set_title(f"{terrain['label']}: {w['gait']}, {end} after {w['cycles']} cycles "
                     f"({w['x']:.2f} m); pattern: {w['pattern']}", fontsize=9)
    axes[-1, 0].set_xlabel('algorithm cycle (black: the leg in swing)')
    return save_figure(fig, path, plt, dpi=90)


def _json(o):
    if hasattr(o, 'tolist'):
        return o.tolist()
    raise TypeError(type(o))


def _names(text: str | None, known: tuple[str, ...], what: str) -> list[str]:
    if not text:
        return list(known)
    names = [n.strip() for n in text.split(',') if n.strip()]
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ValueError(f'--{what}: unknown {", ".join(bad) or "(none given)"} (one of {", ".join(known)})')
    return names


def main(output: str | None = None, workers: int | None = None, seeds: int = C.SEEDS,
         distance: float = C.DISTANCE, terrains: str | None = None, gaits: str | None = None,
         quick: bool = False, progress: bool = True, walk_on: bool = False) -> int:
    all_t = tuple(t.name for t in C.TERRAINS)
    all_g = tuple(g.name for g in C.GAITS)
    try:
        ts = _names(terrains, QUICK_TERRAINS if quick else all_t, 'terrains')
        gs = _names(gaits, QUICK_GAITS if quick else all_g, 'gaits')
    except ValueError as exc:
        print(f'tigerbug course: {exc}', file=sys.stderr)
        return 2
    if quick:
        seeds, distance = 1, min(distance, QUICK_DISTANCE)
    workers = workers if workers is not None else (os.cpu_count() or 1)
    if workers < 1 or seeds < 1 or not (math.isfinite(distance) and 0 < distance <= 3.0):
        print('tigerbug course: --workers and --seeds must be >= 1 and --distance in (0, 3] m', file=sys.stderr)
        return 2
    out = output_directory(output, 'course')
    if out is None:
        return 2
    command = ' '.join(['tigerbug', 'course', *sys.argv[2:]]) if sys.argv and 'course' in sys.argv[1:2] \
        else 'tigerbug course'
    if progress:
        print(f'tigerbug course: {len(ts)} terrains x {len(gs)} gaits, {seeds} seed(s) where random, '
              f'{distance:g} m, {workers} workers (load average {_load()})', flush=True)
    res = run(ts, gs, seeds, distance, workers, command, walk_on)
    files = write(res, out)
    if progress:
        for r in res['table']:
            if r['run']:
                print(f"  {r['terrain']:9s} {r['gait']:13s} success {r['success'] * 100:3.0f} %  falls "
                      f"{r['falls']:2d}  stalls {r['stalls']:2d}  {_mm(r['per_cycle'], '.2f')} mm/cycle  "
                      f"{r['pattern']}")
        print(f"wall time {res['wall_time']:.1f} s (CPU {res['cpu_time']:.1f} s, {res['workers']} workers); "
              f"load average before {res['load_before']}, after {res['load_after']}")
        print('wrote ' + ', '.join(str(f) for f in files))
    return 0
