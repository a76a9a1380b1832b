"""One evaluation of `tigerbug tune`: a headless walk (``tigerbug.experiment.run_walk``) with a
point's gait_controller parameters, and how its result scores.

``run(task)`` is what a worker process (local pool or Dask worker) executes: a plain dict in, a
plain dict out (picklable, JSON-able), never an exception for a bad point -- a point the
controller refuses, or a walk that raises, comes back with ``error`` set and scores as infeasible.

Scoring (``score``), over the runs of one candidate (terrains x seeds):

    fitness     objective ``distance``: mean forward displacement (m, +x of the start) in the
                run's cycles, the thesis' fitness (5.3.2, 6.3.2); ``speed``: the same over the
                walk's simulated time (m/s); ``margin``: the mean of each run's smallest static
                stability margin (m), the walk having to cover at least ``min_distance``
    violation   constraints, >= 0, 0 when feasible: every fall counts 1; a run whose smallest
                static stability margin is below ``min_margin`` adds its shortfall in cm (a
                statically unstable cycle, margin < 0, when min_margin is 0); an error counts 10;
                for ``margin``, a shortfall of distance below ``min_distance`` adds it in cm
    loss        what the optimiser minimises: -fitness when feasible, else INFEASIBLE + violation
                (every infeasible point ranks below every feasible one, the less violating higher)
"""
from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

OBJECTIVES = ('distance', 'speed', 'margin')
#: Loss of an infeasible point before its violation is added (a feasible loss is -fitness, and
#: no feasible walk here makes more than a few metres, so every feasible loss is below this).
INFEASIBLE = 100.0
_ERROR_VIOLATION = 10.0


def run(task: Mapping[str, Any]) -> dict[str, Any]:
    """Run one walk: ``task`` has ``parameters`` (gait_controller parameters), ``physics``,
    ``terrain``, ``seed``, ``cycles``, and optionally ``checked``: True where the caller has
    already found that gait_controller accepts the parameters (``space.refusal``: a study does so
    for every candidate, before it sends the walks), so the walk does not ask again. Returns the
    walk's metrics (see ``metrics``) plus ``wall``
    and ``cpu`` (s of wall-clock and of this process' CPU time: on a shared machine they differ)
    and ``worker`` (host:pid); ``error`` (str) instead of metrics if it failed."""
    t0, c0 = time.perf_counter(), time.process_time()
    out: dict[str, Any] = {'worker': f'{socket.gethostname()}:{os.getpid()}'}
    try:
        out.update(walk(task['parameters'], physics=task['physics'], terrain=task['terrain'],
                        seed=int(task['seed']), cycles=int(task['cycles']),
                        checked=task.get('checked') is True))
    except Exception as exc:            # a refused point or a failed walk: infeasible, not fatal
        out['error'] = f'{type(exc).__name__}: {exc}'
    out['wall'] = time.perf_counter() - t0
    out['cpu'] = time.process_time() - c0
    return out


def walk(parameters: Mapping[str, Any], *, physics: str, terrain: str, seed: int, cycles: int,
         checked: bool = False) -> dict:
    """The metrics of one headless walk (``tigerbug.experiment.run_walk``) with these
    gait_controller parameters: the gait they name, its parameters at their ``rate_hz`` (swing-time
    bounds in cycles as gait_controller makes them), and one differential leg motion
    (``step_length``) forward (+x) per algorithm cycle, as in the thesis' Table 3. ``checked``:
    the caller has found ``refusal(parameters)`` None already (the check is not repeated)."""
    from ..experiment import run_walk
    from ..gait.base import BodyStep
    from .space import config_with, refusal
    reason = None if checked else refusal(parameters)
    if reason:
        raise ValueError(f'refused by gait_controller: {reason}')
    config = config_with(parameters)
    params = config.effective_gait_params()
    result = run_walk(config.gait, params, BodyStep(params.step_length, 0.0, 0.0), cycles=cycles,
                      physics=physics, terrain=terrain, seed=seed,
                      rate_hz=config.rate_hz, traces=False)
    out = metrics(result)
    out['sim_time'] = cycles / config.rate_hz
    return out


def metrics(result) -> dict[str, Any]:
    """The fields of a ``WalkResult`` a study keeps, as plain floats and ints; ``distance`` is the
    forward displacement (+x of the start frame, the thesis' "effective forward displacement")."""
    return {
        'distance': float(result.displacement[0]),
        'lateral': float(result.displacement[1]),
        'yaw': float(result.displacement[2]),
        'falls': int(result.falls),
        'min_margin': float(result.min_margin),
        'slip': float(result.slip),
        'fed': float(result.fed),
        'dragged': int(result.dragged),
        'pattern': str(result.pattern or ''),
    }


@dataclass(frozen=True)
class Score:
    fitness: float          # the objective (bigger is better), mean over the runs
    violation: float        # >= 0; 0: feasible
    loss: float             # what the optimiser minimises

    @property
    def feasible(self) -> bool:
        return self.violation <= 0.0


def score(runs: Sequence[Mapping[str, Any]], objective: str = 'distance', min_margin: float = 0.0,
          min_distance: float = 0.0) -> Score:
    """The score of one candidate from its runs' results (see the module docstring)."""
    if objective not in OBJECTIVES:
        raise ValueError(f'unknown objective {objective!r}; known: {", ".join(OBJECTIVES)}')
    if not runs:
        raise ValueError('no runs to score')
    violation = 0.0
    values = []
    for r in runs:
        if r.get('error'):
            violation += _ERROR_VIOLATION
            continue
        violation += r['falls']
        violation += max(0.0, min_margin - r['min_margin']) * 100.0
        if objective == 'distance':
            values.append(r['distance'])
        elif objective == 'speed':
            values.append(r['distance'] / r['sim_time'] if r['sim_time'] > 0 else 0.0)
        else:
            values.append(r['min_margin'])
            violation += max(0.0, min_distance - r['distance']) * 100.0
    fitness = sum(values) / len(values) if values else -math.inf
    if not math.isfinite(fitness):
        violation = max(violation, _ERROR_VIOLATION)
    loss = -fitness if violation <= 0.0 else INFEASIBLE + violation
    return Score(float(fitness), float(violation), float(loss))


__all__ = ['OBJECTIVES', 'INFEASIBLE', 'Score', 'metrics', 'run', 'score', 'walk']
