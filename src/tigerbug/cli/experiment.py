"""`tigerbug experiment table3|table4|walks|priority|all`: the thesis' chapter 5, like for like, on
the virtual TigerBugs, written as a report beside the thesis' numbers.

    tigerbug experiment all -o DIR [--physics kinematic,mujoco] [--workers N] [--quick]

Writes DIR/report.md (the tables, thesis beside ours, and what they show), DIR/results.json (every
number, with the command, the machine's load average and the wall time of each part) and the
figures DIR/table3.png, table4.png, walks_posture.png, walks_turns.png, priority.png. The
experiments are ``tigerbug.experiment.chapter5``; every walk is one ``tigerbug.experiment.run_walk``.
``--quick`` runs a small version of each (a few sets, one start per row, short walks) in seconds.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from .tables import cell as _f, load_average as _load, md_table, output_directory, pyplot, save_figure

EXPERIMENTS = ('table3', 'table4', 'walks', 'priority')


def _mmm(s: dict) -> str:
    return f"{_f(s['min'], 'g')} / {_f(s['median'], 'g')} / {_f(s['max'], 'g')}" if s else '-'


# ---- running ----
def run(what: str, physics: list[str], quick: bool, workers: int, progress=None) -> dict:
    from ..experiment import chapter5 as c5
    say = progress or (lambda _msg: None)
    parts = EXPERIMENTS if what == 'all' else (what,)
    res: dict[str, Any] = {'command': ' '.join(['tigerbug', 'experiment', *sys.argv[2:]]) if sys.argv else '',
                           'physics': physics, 'quick': quick, 'workers': workers, 'timing': {}}
    few_sets = c5.THESIS_TABLE3[:2] if quick else c5.THESIS_TABLE3
    one_per_row = [c5.starts_with(n)[0] for n in (0, 3, 6)] if quick else None
    c3 = 30 if quick else c5.CYCLES3
    c4 = 60 if quick else c5.CYCLES4
    for part in parts:
        t0 = time.perf_counter()
        load0 = _load()
        say(f'{part}: running (load average {load0})')
        if part == 'table3':
            res['table3'] = c5.table3(physics, sets=few_sets, cycles=c3, workers=workers)
            if 'mujoco' in physics:
                res['table3']['loss_sensitivity'] = c5.loss_sensitivity(cycles=c3, workers=workers)
        elif part == 'table4':
            res['table4'] = c5.table4({**c5.RULE_SETS, **c5.TABLE4_VARIANTS}, cycles=c4, starts=one_per_row,
                                      workers=workers)
            bodies = [p for p in physics if p != 'none']
            res['table4']['body_check'] = c5.body_check(c5.RULE_SETS['default'], bodies, cycles=c4,
                                                        workers=workers, rows=(0, 3, 6) if quick else range(7))
        elif part == 'walks':
            postures = dict(list(c5.POSTURES.items())[1:2]) if quick else None
            radii = (c5.TURN_RADII[1],) if quick else c5.TURN_RADII
            res['walks'] = c5.walks(physics, ('tripod',) if quick else ('tripod', 'free'),
                                    40 if quick else 200, postures, radii, workers)
        elif part == 'priority':
            res['priority'] = c5.priority(physics=[p for p in physics if p == 'kinematic'] or physics[:1],
                                          cycles4=c4, cycles3=c3, sets=few_sets, starts=one_per_row, workers=workers)
        res['timing'][part] = dict(seconds=round(time.perf_counter() - t0, 1), load_before=load0,
                                   load_after=_load())
        say(f'{part}: {res["timing"][part]["seconds"]} s')
    return res


# ---- writing ----
def write(res: dict, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / 'results.json']
    (out / 'results.json').write_text(json.dumps(res, indent=1, default=_json))
    md = ['# TigerBug: the thesis\' chapter 5, like for like', '',
          f"`{res['command']}` -- bodies: {', '.join(res['physics'])}"
          f"{' (quick: a small version of each experiment)' if res['quick'] else ''}. "
          'Load average (1, 5, 15 min) before / after each part, and its wall time: ' +
          '; '.join(f"{k} {v['load_before']} / {v['load_after']}, {v['seconds']} s" for k, v in res['timing'].items())
          + '.', '']
    plt = pyplot()
    if 'table3' in res:
        md += _table3_md(res['table3'])
        files.append(_table3_png(res['table3'], out / 'table3.png', plt))
    if 'table4' in res:
        md += _table4_md(res['table4'])
        files.append(_table4_png(res['table4'], out / 'table4.png', plt))
    if 'walks' in res:
        md += _walks_md(res['walks'])
        files += _walks_png(res['walks'], out, plt)
    if 'priority' in res:
        md += _priority_md(res['priority'])
        files.append(_priority_png(res['priority'], out / 'priority.png', plt))
    (out / 'report.md').write_text('\n'.join(md) + '\n')
    files.append(out / 'report.md')
    return files


def _json(o):
    if hasattr(o, 'tolist'):
        return o.tolist()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    raise TypeError(type(o))


def _table3_md(t: dict) -> list[str]:
    runs = t['runs']
    md = ['## Table 3: distance in 250 algorithm cycles (5.3.2)', '',
          f"Forward (+x) from standing, {t['cycles']} cycles at {t['rate_hz']:g} Hz; distance = the "
          'straight line the body moved (the thesis: a tape measure); efficiency = distance / '
          '(cycles x differential leg motion), the share of the nominal travel made.', '']
    keys = list(runs)
    n = len(runs[keys[0]]['rows']) if keys else 0
    rows3 = []
    for i in range(n):
        r0 = runs[keys[0]]['rows'][i]
        rows3.append([f"{r0['max_r']:g}", f"{r0['step_mm']} mm", f"{r0['swing_mm']} mm",
                      f"{r0['thesis_cm']:.1f} cm ({r0['thesis_efficiency'] * 100:.0f} %)",
                      *(f"{runs[k]['rows'][i]['distance_cm']:.1f} cm ({runs[k]['rows'][i]['efficiency'] * 100:.0f} %)"
                        for k in keys)])
    md += md_table(['max R', 'step', 'swing', 'thesis', *keys], rows3)
    summary = [['thesis', 1, _blocks(t['thesis_trend']), '0.95 / 6 / 60', '-',
                '77-83 % of it lost, cause not separable']]
    for k, v in runs.items():
        rows = v['rows']
        nominal = sum(x['fed_cm'] + x['waited_cm'] for x in rows)
        waited = sum(x['waited_cm'] for x in rows) / nominal * 100
        body = sum(x['lost_body_cm'] for x in rows) / nominal * 100
        f = v['furthest']
        summary.append([k, _f(v['spearman_rho'], '.2f'), _blocks(v['trend']),
                        f"{f['max_r']:g} / {f['step_mm']} / {f['swing_mm']}", sum(x['falls'] for x in rows),
                        f'{waited:.0f} % / {body:.0f} %'])
    md += [''] + md_table(['run', 'Spearman rho vs the thesis', 'within-block trend 5/60 < 5/80 < 6/60',
                           'furthest set', 'falls', 'nominal lost to waiting / to the body'], summary)
    if t.get('loss_sensitivity'):
        md += ['', 'Losses of the MuJoCo model, one at a time, on 0.9 / 5 mm / 60 mm (no fit to the 12 '
               'numbers: the model keeps its defaults everywhere else):', '']
        md += md_table(['variant', 'distance', 'efficiency', 'foot slip', 'falls'],
                       [[x['variant'], f"{x['distance_cm']:.1f} cm", f"{x['efficiency'] * 100:.0f} %",
                         f"{x['slip_cm']:.1f} cm", x['falls']] for x in t['loss_sensitivity']])
    md.append('')
    return md


def _blocks(trend: dict) -> str:
    b = trend['blocks']
    return ('every block' if trend['every_block'] else 'not every block') + ' (' + \
        ', '.join(f"{k}: {'yes' if v else 'no'}" for k, v in b.items()) + ')'


def _table3_png(t: dict, path: Path, plt) -> Path:
    runs = t['runs']
    keys = list(runs)
    fig, ax = plt.subplots(figsize=(11, 4.5))
    rows0 = runs[keys[0]]['rows']
    n = len(rows0)
    w = 0.8 / (len(keys) + 1)
    x = range(n)
    ax.bar([i - 0.4 + w / 2 for i in x], [r['thesis_efficiency'] * 100 for r in rows0], w, label='thesis', color='k')
    for j, k in enumerate(keys):
        ax.bar([i - 0.4 + w * (j + 1.5) for i in x], [r['efficiency'] * 100 for r in runs[k]['rows']], w, label=k)
    ax.set_xticks(list(x))
    ax.set_xticklabels([f"{r['max_r']:g}/{r['step_mm']}/{r['swing_mm']}" for r in rows0], rotation=30, fontsize=8)
    ax.set_ylabel('efficiency: distance / (250 x step), %')
    ax.set_title('Table 3: max R / differential leg motion (mm) / swing distance (mm)')
    ax.legend(fontsize=8, ncol=3)
    ax.grid(axis='y', alpha=0.3)
    return save_figure(fig, path, plt)


def _table4_md(t: dict) -> list[str]:
    md = ['## Table 4: convergence to the tripod (5.4)', '',
          f"Walking +y at 5 mm a cycle (60 mm swing), {t['cycles']} cycles from each start; the tripod is "
          f"recognised at its {t['repeats']}th repetition (5.4.1). A repetition read as a whole period "
          '(both tripods swing; 24 cycles here) is the primary reading, as one tripod step (12) the '
          'other. Each cell: min / median / max over the starts of the row (a start that did not reach '
          "the tripod counts as never: '-'). 'least possible': the least recognition any rule deciding "
          'when legs lift could reach from each start, median of the row, in the model of '
          'tigerbug.experiment.chapter5.least_recognition (no two neighbours in the air, swings at the '
          "gait's pace, the feet within the steady stroke): with a half first step from mid-stroke "
          "(what start_in_step does), in brackets with whole swings only (the thesis' swing) and with the "
          'fastest swing the swing-time bounds allow.', '']
    for v in t['runs'].values():
        md += [f"### rules {v['rules']}, legs starting in swing: {v['start_reading']}", '']
        md += md_table(['swing legs', 'starts', 'thesis', 'tripod', 'recognised, whole period', 'median < thesis?',
                        'least possible (whole swings; fastest)', 'recognised, one step', 'least possible',
                        'tripod begins'],
                       [[r['swing'], r['starts'], r['thesis_cycles'], f"{r['tripod']}/{r['starts']}",
                         _mmm(r['period']), 'yes' if r['faster'] else 'NO',
                         f"{_f(r['bound_period']['median'], 'g')} ({_f(r['bound_whole']['median'], 'g')}; "
                         f"{_f(r['bound_fastest']['median'], 'g')})",
                         _mmm(r['step']), _f(r['bound_step']['median'], 'g'), _mmm(r['onset'])] for r in v['rows']])
        md.append('')
    if t.get('body_check'):
        md += ['The same walks on the bodies (one start per row, default rules, legs in swing at the apex): '
               'the gait is open loop, so its modes are the same on every body.', '']
        md += md_table(['body', 'start', 'same support sequence', 'recognised', 'falls', 'least margin'],
                       [[x['physics'], ''.join('W' if b else 'S' for b in x['start']),
                         'yes' if x['same_sequence'] else 'NO', _f(x['recognised'], 'g'), x['falls'],
                         f"{x['min_margin_mm']:.1f} mm"] for x in t['body_check']])
        md.append('')
    return md


def _table4_png(t: dict, path: Path, plt) -> Path:
    fig, ax = plt.subplots(figsize=(9, 4.5))
    rows = range(7)
    ax.plot(rows, [THESIS4[n] for n in rows], 'ks-', label='thesis', lw=2)
    for k, v in t['runs'].items():
        ys = [r['period']['median'] if r['period']['median'] is not None else float('nan') for r in v['rows']]
        ax.plot([r['swing'] for r in v['rows']], ys, 'o-', label=f'{k}: whole period')
    ax.set_xlabel('legs starting in swing')
    ax.set_ylabel('cycles to recognition (median of the row)')
    ax.set_title('Table 4: the tripod recognised at its 4th repetition')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path, plt)


def _walks_md(w: dict) -> list[str]:
    md = ['## The walks of 5.2 (Figures 16-20)', '',
          f"Walking +x at 5 mm a cycle for {w['cycles']} cycles under a body posture (Figures 16-18: the "
          'thesis shows photographs of the postures held while standing and walking), and turning about '
          'radii (Figures 19-20: pi/15 and pi/12 rad of yaw per 15 mm stride, i.e. radii of 72 and 57 mm, '
          'and wider ones). Body roll/pitch: the mean while walking; the radius: a circle fitted to the '
          "body's path.", '']
    md += md_table(['body', 'gait', 'posture', 'roll', 'pitch', 'distance', 'falls', 'least margin'],
                   [[x['physics'], x['gait'], x['posture'], f"{x['roll']:.3f} rad", f"{x['pitch']:.3f} rad",
                     f"{x['distance_cm']:.1f} cm", x['falls'], f"{x['min_margin_mm']:.1f} mm"] for x in w['posture']])
    md += [''] + md_table(
        ['body', 'gait', 'radius asked', 'radius walked', 'turned', 'distance', 'falls', 'pattern'],
        [[x['physics'], x['gait'],
          f"{_f(x['radius'] * 1000, '.0f')} mm" if x['radius'] else 'straight',
          f"{_f(x['measured_radius'] * 1000, '.0f')} mm" if x['measured_radius'] else _f(x['measured_radius'], '.0f'),
          f"{math.degrees(x['heading']):.0f} deg", f"{x['distance_cm']:.1f} cm", x['falls'], x['pattern'] or '-']
         for x in w['turns']])
    md.append('')
    return md


def _walks_png(w: dict, out: Path, plt) -> list[Path]:
    import numpy as np
    p1 = out / 'walks_posture.png'
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for x in w['posture']:
        tr = np.array(x['trace'])
        if not len(tr):
            continue
        lab = f"{x['physics']}/{x['gait']}: {x['posture'][:18]}"
        axes[0].plot(tr[:, 2], lw=0.8, label=lab)
        axes[1].plot(tr[:, 3], lw=0.8, label=lab)
    axes[0].set_title('body roll while walking (rad)')
    axes[1].set_title('body pitch while walking (rad)')
    for ax in axes:
        ax.set_xlabel('algorithm cycle')
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=5, ncol=2)
    save_figure(fig, p1, plt)
    p2 = out / 'walks_turns.png'
    fig, ax = plt.subplots(figsize=(7, 7))
    for x in w['turns']:
        xy = np.array(x['xy'])
        if len(xy):
            r = x['radius']
            ax.plot(xy[:, 0], xy[:, 1], lw=1, label=f"{x['physics']}/{x['gait']}: "
                    f"{'straight' if not r else f'R {r * 1000:.0f} mm'}")
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_title('Turning about radii (cf. Figures 19, 20): the body\'s path')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6)
    save_figure(fig, p2, plt)
    return [p1, p2]


def _priority_md(p: dict) -> list[str]:
    md = ['## Leg prioritisation (6.3.4)', '',
          'The order in which the legs are checked for a swing: lru (least recently swung first, 4.5.4), '
          'fixed (legs 1..6), adaptive (most restricted first). Yielding to a more restricted neighbour '
          '(a default rule) already lets the more restricted of two candidates go first whatever the order, '
          'so the priorities are compared without it; the default rules are the reference.', '']
    t3 = p['table3']['runs']
    turning = list(p.get('table4_turning', {}).get('runs', {}).values())
    rows = []
    for i, v in enumerate(p['table4']['runs'].values()):
        pr = v['rules']
        t3k = next((x for x in t3.values() if x['rules'] == pr), None)
        eff = sum(r['efficiency'] for r in t3k['rows']) / len(t3k['rows']) * 100 if t3k else math.nan
        tv = turning[i]['rows'] if i < len(turning) else []
        rows.append([pr, ', '.join(_f(r['period']['median'], 'g') for r in v['rows']),
                     f"{sum(r['tripod'] for r in v['rows'])}/{sum(r['starts'] for r in v['rows'])}",
                     ', '.join(_f(r['period']['median'], 'g') for r in tv),
                     f"{sum(r['tripod'] for r in tv)}/{sum(r['starts'] for r in tv)}", f'{eff:.0f} %',
                     _f(t3k['spearman_rho'] if t3k else None, '.2f')])
    md += md_table(['priority', 'Table 4 median recognition per row (whole period), 0..6 legs in swing',
                    'tripod starts', 'the same turning in place', 'tripod starts', 'Table 3 mean efficiency',
                    'Spearman rho'], rows)
    md.append('')
    return md


def _priority_png(p: dict, path: Path, plt) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(range(7), [THESIS4[n] for n in range(7)], 'ks-', label='thesis (LRU, robot)')
    for v in p['table4']['runs'].values():
        ax.plot([r['swing'] for r in v['rows']],
                [r['period']['median'] if r['period']['median'] is not None else float('nan') for r in v['rows']],
                'o-', label=v['rules'])
    ax.set_xlabel('legs starting in swing')
    ax.set_ylabel('median cycles to recognition')
    ax.set_title('Leg prioritisation: convergence (Table 4)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path, plt)


THESIS4 = {0: 367, 1: 213, 2: 115, 3: 177, 4: 101, 5: 147, 6: 181}


def main(what: str = 'all', output: str | None = None, physics: str = 'kinematic,mujoco', quick: bool = False,
         workers: int = 1, progress: bool = True) -> int:
    if what not in (*EXPERIMENTS, 'all'):
        print(f'tigerbug experiment: unknown experiment {what!r} (one of {", ".join(EXPERIMENTS)}, all)',
              file=sys.stderr)
        return 2
    bodies = [p.strip() for p in physics.split(',') if p.strip()]
    bad = [p for p in bodies if p not in ('kinematic', 'mujoco')]
    if not bodies or bad:
        print(f'tigerbug experiment: --physics takes kinematic and/or mujoco, got {physics!r}', file=sys.stderr)
        return 2
    if workers < 1:
        print('tigerbug experiment: --workers must be >= 1', file=sys.stderr)
        return 2
    out = output_directory(output, 'experiment')
    if out is None:
        return 2
    say = (lambda m: print(m, flush=True)) if progress else None
    res = run(what, bodies, quick, workers, say)
    files = write(res, out)
    if progress:
        print('wrote ' + ', '.join(str(f) for f in files))
    return 0
