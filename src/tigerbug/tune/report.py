"""What a study found, from its journal: the convergence of each optimiser, the swarm's spread,
the held-out comparison, and the files `tigerbug tune` writes into the study directory:

    best_params.yaml   the tuned parameters as a ROS 2 parameter file for gait_controller
                       (``tigerbug up --params FILE``, ``ros2 run ... --ros-args --params-file FILE``)
    report.md          configuration, convergence per iteration, comparison table, verdict
    report.json        the same numbers, machine-readable
    convergence.png    best fitness per iteration (optimiser and random search) and swarm spread

Swarm spread: per iteration, the standard deviation of each searched parameter over the
iteration's candidates, in units of its search range (a choice: its index over the number of
choices less one), averaged over the parameters: about 0.29 for a uniform scatter, 0 when the
swarm has collapsed onto a point.
"""
from __future__ import annotations

import math
import os
import statistics
from pathlib import Path
from typing import Any, Mapping, Sequence

from .evaluate import score
from .space import SearchSpace

PARAMS_FILE = 'best_params.yaml'
#: The parameter file's node key: gait_controller in any namespace (rcl's wildcard syntax).
NODE_KEY = '/**/gait_controller'
SIGNIFICANT = 4                         # significant digits of a tuned value in the parameter file
SET_LABELS = {'thesis': "thesis' best set (Table 3: 0.95 / 6 mm / 60 mm)", 'defaults': 'gait_controller defaults',
              'tuned': 'tuned', 'random': 'random search best'}


def round_point(space: SearchSpace, point: Mapping[str, Any]) -> dict[str, Any]:
    """``point`` with each number rounded to SIGNIFICANT digits, kept inside its bounds (what the
    parameter file holds, and so what the held-out comparison walks)."""
    out = {}
    for d in space.dimensions:
        v = point[d.name]
        if not d.categorical:
            v = float(f'{float(v):.{SIGNIFICANT}g}')
            v = min(max(v, d.lower), d.upper)
        out[d.name] = v
    return out


def _complete_candidates(config, records: Sequence[Mapping], label: str) -> dict[int, dict]:
    need = {(t, s) for t in config.terrains for s in config.seeds}
    by_index: dict[int, dict] = {}
    for rec in records:
        if rec.get('kind') != 'tune' or rec.get('opt') != label:
            continue
        c = by_index.setdefault(rec['index'], {'gen': rec['gen'], 'point': rec['point'], 'runs': {}})
        c['runs'][(rec['terrain'], rec['seed'])] = rec['result']
    return {i: c for i, c in by_index.items() if set(c['runs']) >= need}


def summarise_tuning(config, space: SearchSpace, records: Sequence[Mapping]) -> dict:
    """Per optimiser: every complete candidate's score, each iteration's best and spread, the best."""
    out: dict[str, Any] = {'optimisers': {}}
    for label in config.labels:
        cands = _complete_candidates(config, records, label)
        rows = []
        for index in sorted(cands):
            c = cands[index]
            runs = [c['runs'][(t, s)] for t in config.terrains for s in config.seeds]
            sc = score(runs, config.objective, config.min_margin, config.min_distance)
            rows.append({'index': index, 'gen': c['gen'], 'point': c['point'], 'fitness': sc.fitness,
                         'violation': sc.violation, 'loss': sc.loss, 'feasible': sc.feasible,
                         'falls': sum(r.get('falls', 0) for r in runs),
                         'wall': sum(r.get('wall', 0.0) for r in runs)})
        gens = []
        best_so_far = None
        for g in sorted({r['gen'] for r in rows}):
            in_gen = [r for r in rows if r['gen'] == g]
            gen_best = min(in_gen, key=lambda r: r['loss'])
            if best_so_far is None or gen_best['loss'] < best_so_far['loss']:
                best_so_far = gen_best
            coords = [space.unit_coordinates(r['point']) for r in in_gen]
            spread = (statistics.fmean(statistics.pstdev(col) for col in zip(*coords))
                      if len(coords) > 1 else 0.0)
            gens.append({'gen': g, 'candidates': len(in_gen), 'feasible': sum(r['feasible'] for r in in_gen),
                         'gen_best': _fit(gen_best), 'best': _fit(best_so_far),
                         'best_feasible': best_so_far['feasible'], 'spread': spread})
        feasible = [r for r in rows if r['feasible']]
        best = min(feasible, key=lambda r: r['loss']) if feasible else None
        out['optimisers'][label] = {'candidates': len(rows), 'feasible': len(feasible),
                                    'iterations': gens, 'best': best,
                                    'walk_wall': sum(r['wall'] for r in rows)}
    return out


def _fit(row: Mapping) -> float | None:
    return row['fitness'] if row['feasible'] else None


def summarise(config, space: SearchSpace, records: Sequence[Mapping]) -> dict:
    """``summarise_tuning`` plus the held-out comparison and the verdict."""
    out = summarise_tuning(config, space, records)
    sets: dict[str, Any] = {}
    for rec in records:
        if rec.get('kind') != 'holdout':
            continue
        s = sets.setdefault(rec['set'], {'parameters': rec['point'], 'runs': {}})
        s['runs'][(rec['terrain'], rec['seed'])] = rec['result']
    need = [(t, s) for t in config.terrains for s in config.holdout_seeds]
    comparison = {}
    for name, s in sets.items():
        if not all(k in s['runs'] for k in need):
            continue
        runs = [s['runs'][k] for k in need]
        sc = score(runs, config.objective, config.min_margin, config.min_distance)
        per = [score([r], config.objective, config.min_margin, config.min_distance) for r in runs]
        values = [p.fitness for p in per]
        comparison[name] = {
            'parameters': s['parameters'], 'fitness': sc.fitness, 'feasible': sc.feasible,
            'violation': sc.violation,
            'std': statistics.pstdev(values) if all(math.isfinite(v) for v in values) else math.nan,
            'per_run': values,
            'distance': _mean(r.get('distance') for r in runs),
            # forward displacement over the nominal travel (cycles x step_length, 5.3.2): what the
            # gait made of its pace, apart from the pace itself
            'efficiency': _mean(r.get('distance') for r in runs) / (config.cycles * float(s['parameters']['step_length']))
            if s['parameters'].get('step_length') else math.nan,
            'falls': sum(r.get('falls', 0) for r in runs if not r.get('error')),
            'errors': sum(1 for r in runs if r.get('error')),
            'min_margin': min((r['min_margin'] for r in runs if not r.get('error')), default=math.nan),
            'slip': _mean(r.get('slip') for r in runs),
            'patterns': sorted({r.get('pattern', '') for r in runs if r.get('pattern')}),
            'seed_invariant': len(config.holdout_seeds) > 1 and all(
                len({repr(v) for (t, _), v in zip(need, values) if t == terrain}) == 1
                for terrain in config.terrains),
        }
    out['comparison'] = comparison
    out['verdict'] = verdict(comparison, config)
    return out


def _mean(values) -> float:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return statistics.fmean(vals) if vals else math.nan


def verdict(comparison: Mapping, config) -> dict:
    """Did the tuned set beat the thesis' best set on the held-out seeds, and by how much."""
    t, h = comparison.get('tuned'), comparison.get('thesis')
    if t is None or h is None:
        return {'beat': False, 'text': 'no tuned set (no feasible candidate) or no held-out comparison'}
    diffs = [a - b for a, b in zip(t['per_run'], h['per_run'])]
    margin = t['fitness'] - h['fitness']
    wins = sum(d > 0 for d in diffs)
    unit, scale = _unit(config.objective)
    rel = margin / abs(h['fitness']) * 100 if h['fitness'] not in (0.0,) and math.isfinite(h['fitness']) else math.nan
    beat = bool(t['feasible'] and margin > 0 and (not h['feasible'] or wins == len(diffs)))
    n = len(diffs)
    if not t['feasible']:
        text = (f'The tuned set did NOT beat the thesis\' best set: on the held-out seeds it fell '
                f'{t["falls"]} time(s) or was statically unstable (violation {t["violation"]:.2f}; the thesis\' '
                f'set: {h["falls"]} fall(s), violation {h["violation"]:.2f}); its {config.objective} there: '
                f'{margin * scale:+.2f} {unit} ({rel:+.0f} %) against the thesis\' set, better on {wins} of {n}.')
    elif beat:
        text = (f'The tuned set beat the thesis\' best set on the held-out seeds by {margin * scale:.2f} '
                f'{unit} ({rel:+.0f} %), mean of {n} walk{"s" if n != 1 else ""}, better on {wins} of {n}.')
    else:
        text = (f'The tuned set did NOT beat the thesis\' best set on every held-out seed: mean '
                f'difference {margin * scale:+.2f} {unit} ({rel:+.0f} %), better on {wins} of {n}.')
    if t.get('seed_invariant') and h.get('seed_invariant'):
        text += (' Note: on this body and terrain the seed changes nothing (deterministic physics, '
                 'unseeded terrain), so the held-out walks repeat the tuning walks and show no '
                 'generalisation; tune on a seeded terrain (e.g. --terrain flat,rubble) for that.')
    return {'beat': beat, 'margin': margin, 'relative_percent': rel, 'wins': wins, 'walks': n,
            'unit': unit, 'text': text}


def _unit(objective: str) -> tuple[str, float]:
    return {'distance': ('cm', 100.0), 'speed': ('cm/s', 100.0), 'margin': ('mm', 1000.0)}[objective]


# ---- files ----
def node_parameters(parameters: Mapping[str, Any]) -> dict[str, Any]:
    """The parameters for the file: the walk's, plus ``max_linear_speed`` raised (never lowered
    below gait_controller's default) to the walked pace, step_length x rate_hz, so that cmd_vel
    can ask for it."""
    from ..controller import ControllerConfig
    out = dict(parameters)
    if 'step_length' in out and 'rate_hz' in out:
        pace = math.ceil(float(out['step_length']) * float(out['rate_hz']) * 1000.0) / 1000.0
        out['max_linear_speed'] = max(ControllerConfig().max_linear_speed, min(pace, 1.0))
    return out


def pace(parameters: Mapping[str, Any]) -> float | None:
    """m/s: the forward speed of the tuned walk (one step_length per cycle)."""
    if 'step_length' in parameters and 'rate_hz' in parameters:
        return float(parameters['step_length']) * float(parameters['rate_hz'])
    return None


def params_yaml(parameters: Mapping[str, Any], comment: Sequence[str] = ()) -> str:
    """A ROS 2 parameter file setting ``parameters`` on gait_controller (in any namespace)."""
    import yaml
    body = yaml.safe_dump({NODE_KEY: {'ros__parameters': node_parameters(parameters)}}, sort_keys=False,
                          default_flow_style=False)
    head = ''.join(f'# {line}\n' for line in comment)
    return head + body


def write_params_file(path: Path, parameters: Mapping[str, Any], comment: Sequence[str] = ()) -> None:
    tmp = Path(str(path) + '.tmp')
    tmp.write_text(params_yaml(parameters, comment))
    os.replace(tmp, path)


def write_outputs(directory: Path, config, space: SearchSpace, summary: Mapping, extra: Mapping | None = None) -> list[Path]:
    """best_params.yaml (if a tuned set exists), report.md, report.json, convergence.png."""
    from .journal import write_json_atomic
    directory = Path(directory)
    files = []
    tuned = summary['comparison'].get('tuned')
    if tuned is not None:
        unit, scale = _unit(config.objective)
        comment = [f'gait_controller parameters tuned by `tigerbug tune` ({config.optimizer}, '
                   f'{config.swarm} x {config.iterations}, {config.cycles}-cycle walks, {config.physics}, '
                   f'{", ".join(config.terrains)})',
                   f'held-out {config.objective}: {tuned["fitness"] * scale:.2f} {unit} '
                   f'(thesis\' best set: {summary["comparison"]["thesis"]["fitness"] * scale:.2f} {unit})'
                   if 'thesis' in summary['comparison'] else '',
                   'use: tigerbug up --params FILE   or   ros2 run tigerbug_control gait_controller '
                   '--ros-args --params-file FILE',
                   f'walk at the tuned pace: cmd_vel linear.x = {pace(tuned["parameters"]):.3f} m/s '
                   f'(step_length x rate_hz)' if pace(tuned['parameters']) else '']
        write_params_file(directory / PARAMS_FILE, tuned['parameters'], [c for c in comment if c])
        files.append(directory / PARAMS_FILE)
    data = {'config': config.to_dict(), **_jsonable(summary), **(dict(extra) if extra else {})}
    write_json_atomic(directory / 'report.json', data)
    files.append(directory / 'report.json')
    png = directory / 'convergence.png'
    figure(summary, config, png)
    files.append(png)
    md = directory / 'report.md'
    md.write_text(markdown(summary, config, space, extra or {}))
    files.append(md)
    return files


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def figure(summary: Mapping, config, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    unit, scale = _unit(config.objective)
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for label, opt in summary['optimisers'].items():
        gens = opt['iterations']
        x = [g['gen'] + 1 for g in gens]
        best = [g['best'] * scale if g['best'] is not None else math.nan for g in gens]
        gbest = [g['gen_best'] * scale if g['gen_best'] is not None else math.nan for g in gens]
        line, = ax.plot(x, best, lw=1.8, label=f'{label}: best so far')
        ax.plot(x, gbest, ls='none', marker='.', color=line.get_color(), label=f'{label}: best of the iteration')
        ax2.plot(x, [g['spread'] for g in gens], lw=1.5, color=line.get_color(), label=label)
    comp = summary.get('comparison', {})
    if 'thesis' in comp and comp['thesis']['feasible']:
        ax.axhline(comp['thesis']['fitness'] * scale, color='k', ls='--', lw=0.9,
                   label="thesis' best set (held-out seeds)")
    ax.set_ylabel(f'{config.objective} ({unit})')
    ax.set_title(f'tigerbug tune: {config.space} gait, {config.optimizer} x{config.swarm}, '
                 f'{config.cycles}-cycle walks ({config.physics})')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax2.set_ylabel('swarm spread (fraction of range)')
    ax2.set_xlabel('iteration')
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f'{v:.4g}'
    return str(v)


def markdown(summary: Mapping, config, space: SearchSpace, extra: Mapping) -> str:
    unit, scale = _unit(config.objective)
    lines = ['# tigerbug tune report', '']
    lines += [f'- search space `{config.space}`: ' + '; '.join(d.describe() for d in space.dimensions),
              f'- optimiser `{config.optimizer}` (nevergrad), {config.swarm} candidates x '
              f'{config.iterations} iterations' + (', random-search baseline of the same budget'
                                                    if len(config.labels) > 1 else ''),
              f'- each candidate: {config.cycles}-cycle walks on `{config.physics}` physics, terrains '
              f'{", ".join(config.terrains)}, tuning seeds {", ".join(map(str, config.seeds))}; objective '
              f'`{config.objective}`, constraints: no fall, static stability margin >= '
              f'{config.min_margin * 1000:g} mm' + (f', distance >= {config.min_distance * 100:g} cm'
                                                    if config.objective == 'margin' else ''),
              f'- held-out seeds (never used in tuning): {", ".join(map(str, config.holdout_seeds))}']
    if config.hold:
        lines.append('- held, not searched: ' + ', '.join(f'{k} = {_fmt(v)}' for k, v in config.hold.items()))
    for k, v in extra.items():
        lines.append(f'- {k}: {v}')
    lines += ['', '## Verdict', '', summary['verdict']['text'], '', '## Comparison on held-out seeds', '']
    comp = summary['comparison']
    names = list(space.names)
    for s in comp.values():
        for k in s['parameters']:
            if k not in names:
                names.append(k)
    head = f'| set | {config.objective} ({unit}) | std | efficiency | falls | min margin (mm) | feasible | ' + \
        ' | '.join(names) + ' |'
    lines += [head, '|' + '---|' * (7 + len(names))]
    for name in ('thesis', 'defaults', 'tuned', 'random'):
        if name not in comp:
            continue
        s = comp[name]
        lines.append(f'| {SET_LABELS[name]} | {s["fitness"] * scale:.2f} | {s["std"] * scale:.2f} | '
                     f'{s["efficiency"] * 100:.0f} % | {s["falls"]} | {s["min_margin"] * 1000:.1f} | {"yes" if s["feasible"] else "NO"} | '
                     + ' | '.join(_fmt(s['parameters'].get(n, '')) for n in names) + ' |')
    lines += ['', 'Efficiency: forward displacement over the nominal travel, cycles x step_length (the share '
              'of its pace a set turned into progress: where a set wins by a longer step_length alone, '
              'this shows it; `--hold step_length=0.006` tunes at the thesis\' pace).', '',
              '## Convergence', '', '![convergence](convergence.png)', '']
    labels = list(summary['optimisers'])
    lines.append('| iteration | ' + ' | '.join(f'{lb} best so far ({unit}) | {lb} iteration best | {lb} spread'
                                                 for lb in labels) + ' |')
    lines.append('|---|' + '---|---|---|' * len(labels))
    iters = max((len(o['iterations']) for o in summary['optimisers'].values()), default=0)
    for i in range(iters):
        cells = []
        for lb in labels:
            gens = summary['optimisers'][lb]['iterations']
            if i < len(gens):
                g = gens[i]
                cells += [_cell(g['best'], scale), _cell(g['gen_best'], scale), f'{g["spread"]:.3f}']
            else:
                cells += ['', '', '']
        lines.append(f'| {i + 1} | ' + ' | '.join(cells) + ' |')
    lines += ['', 'Swarm spread: standard deviation of each searched parameter over the iteration\'s '
              'candidates, as a fraction of its search range, averaged over the parameters.', '']
    if 'tuned' in comp:
        lines += ['## Parameter file', '', f'`{PARAMS_FILE}` (gait_controller parameters):', '', '```yaml',
                  params_yaml(comp['tuned']['parameters']).rstrip(), '```', '',
                  f'    tigerbug up --sim --params {PARAMS_FILE}', '']
    return '\n'.join(lines) + '\n'


def _cell(v: float | None, scale: float) -> str:
    return f'{v * scale:.2f}' if v is not None else 'infeasible'


__all__ = ['round_point', 'summarise_tuning', 'summarise', 'verdict', 'params_yaml', 'write_params_file',
           'write_outputs', 'PARAMS_FILE', 'NODE_KEY']
