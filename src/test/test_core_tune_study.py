"""`tigerbug tune` core: the search space, the score, the journal, a whole (tiny) study on the
kinematic body, and resume by replay of a journal cut short."""
from __future__ import annotations

import argparse
import json
import math
import random
import shutil

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.controller import ControllerConfig
from tigerbug.tune import report as tune_report
from tigerbug.tune.backend import SerialBackend
from tigerbug.tune.cli import seed_list
from tigerbug.tune.evaluate import INFEASIBLE, run, score
from tigerbug.tune.journal import Journal
from tigerbug.tune.space import FIXED, FREE, SPACES, THESIS_BEST, config_with, refusal
from tigerbug.tune.study import JOURNAL, STATE, Study, StudyConfig, StudyError

TINY = dict(space='free', optimizer='pso', swarm=3, iterations=2, cycles=8, physics='none',
            seeds=[0], holdout_seeds=[1000, 1001], seed=5)


def _ok(distance=0.1, falls=0, margin=0.02):
    return {'distance': distance, 'falls': falls, 'min_margin': margin, 'sim_time': 2.0}


def test_space_points_map_to_the_controller_configuration_and_its_checks():
    p = FREE.point({'max_restrictedness': 0.95, 'step_length': 0.006, 'swing_distance': 0.06,
                    'foot_height': 0.03, 'smoothing': 0.1, 'free.near_band': 0.05, 'free.priority': 'adaptive',
                    'free.swing_pace': 1.5, 'free.yield_to_restricted': False, 'free.stagger': True,
                    'free.start_in_step': False, 'free.follow_landing': True})
    cfg = FREE.config(p)
    assert cfg.gait == 'free' and cfg.gait_params.max_restrictedness == 0.95
    assert cfg.gait_params.step_length == 0.006 and cfg.gait_params.smoothing == 0.1
    rules = cfg.gait_params.free_rules                  # the rule switches, as gait_controller's free.*
    assert (rules.near_band, rules.priority, rules.swing_pace, rules.yield_to_restricted, rules.stagger,
            rules.start_in_step, rules.follow_landing) == (0.05, 'adaptive', 1.5, False, True, False, True)
    assert rules.landing_clamp and rules.wait_unsupported           # never searched: kept on
    with pytest.raises(ValueError, match='not one of'):
        FREE.point({**p, 'free.stagger': 1})
    with pytest.raises(ValueError, match='outside'):
        FREE.point({**p, 'swing_distance': 0.5})
    with pytest.raises(ValueError, match='lacks'):
        FREE.point({'step_length': 0.006})
    # a fixed-gait point: the slowest swing is kept above the fastest one
    f = FIXED.point({'gait': 'wave', 'step_length': 0.004, 'stride_length': 0.04, 'min_swing_time': 0.9 * 0.6,
                     'foot_height': 0.02})
    params = FIXED.parameters(f)
    assert params['max_swing_time'] > params['min_swing_time']
    assert refusal(params) is None
    # what gait_controller refuses (validate_config) is refused here too, with its reason
    assert 'workspace' in refusal({'stride_length': 0.12, 'foot_height': 0.08})
    assert 'not gait_controller parameters' in refusal({'swing': 1.0})
    assert 'unknown free gait rule' in refusal({'free.fly': True})
    assert config_with({'rate_hz': 20.0}).rate_hz == 20.0
    coords = FREE.unit_coordinates(p)
    assert all(0.0 <= c <= 1.0 for c in coords)


_UNIT = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(sorted(SPACES)), st.lists(_UNIT, min_size=13, max_size=13))
def test_unit_coordinates_give_checked_points_and_round_trip(name, unit):
    space = SPACES[name]
    u = unit[:len(space.dimensions)]
    point = space.point_at(u)
    assert space.point(point) == point                  # every dimension, in its bounds, plain values
    back = space.unit_coordinates(point)
    again = space.point_at(back)                        # a point's coordinates lead back to it
    assert all(math.isclose(again[k], v, rel_tol=1e-12) if isinstance(v, float) else again[k] == v
               for k, v in point.items())
    for d, a, b in zip(space.dimensions, u, back):
        if d.categorical:                               # a choice's coordinate lies in its own bin
            n = len(d.choices)
            assert min(int(a * n), n - 1) == min(int(b * n), n - 1)
        else:
            assert math.isclose(a, b, abs_tol=1e-9)


def test_unit_coordinates_reach_every_bound_and_choice_and_bad_ones_are_refused():
    lo = FREE.point_at([0.0] * len(FREE.dimensions))
    hi = FREE.point_at([1.0] * len(FREE.dimensions))
    for d in FREE.dimensions:
        if d.categorical:
            assert (lo[d.name], hi[d.name]) == (d.choices[0], d.choices[-1])
            n = len(d.choices)
            assert [d.at((i + 0.5) / n) for i in range(n)] == list(d.choices)
        else:
            assert (lo[d.name], hi[d.name]) == (d.lower, d.upper)
    assert math.isclose(FREE.point_at([0.5] * len(FREE.dimensions))['smoothing'], math.sqrt(0.02 * 0.5))  # log scale
    for bad in ([0.5] * 3, [float('nan')] * len(FREE.dimensions)):
        with pytest.raises(ValueError, match='unit coordinates'):
            FREE.point_at(bad)


def test_the_optimisers_search_the_unit_box():
    p = FREE.parametrization(3)
    values = [p.sample().value for _ in range(200)]
    assert all(v.shape == (len(FREE.dimensions),) and ((v >= 0) & (v <= 1)).all() for v in values)
    again = FREE.parametrization(3)
    assert all((again.sample().value == v).all() for v in values[:5])      # seeded
    lows = sum(v[0] < 0.25 for v in values)
    assert 25 < lows < 75                               # drawn over the whole range, not near the middle
    priority = [FREE.point_at(v)['free.priority'] for v in values]
    assert min(priority.count(c) for c in ('lru', 'fixed', 'adaptive')) > 40     # each choice a third


def test_a_held_parameter_leaves_the_search_and_stays_in_the_walks():
    cfg = StudyConfig(**{**TINY, 'hold': {'step_length': 0.006, 'free.priority': 'fixed'}})
    space = cfg.search_space()
    assert 'step_length' not in space.names and 'free.priority' not in space.names
    assert len(space.names) == len(FREE.names) - 2
    point = {d.name: (d.choices[0] if d.categorical else d.lower) for d in space.dimensions}
    params = space.parameters(point)
    assert params['step_length'] == 0.006 and params['free.priority'] == 'fixed' and params['gait'] == 'free'
    for bad in ({'stride_length': 0.05}, {'step_length': 0.5}, {'free.priority': 'random'}):
        with pytest.raises(StudyError, match='hold'):
            StudyConfig(**{**TINY, 'hold': bad}).validate()


def test_round_point_stays_in_bounds_and_keeps_four_digits():
    d = {d.name: d.upper * (1 - 1e-9) for d in FREE.dimensions}
    r = tune_report.round_point(FREE, d)
    assert all(r[x.name] <= x.upper for x in FREE.dimensions)
    r = tune_report.round_point(FREE, {**d, 'step_length': 0.0061234567})
    assert r['step_length'] == 0.006123


def test_score_distance_with_falls_and_instability_as_constraints():
    s = score([_ok(0.3), _ok(0.1)])
    assert s.feasible and s.fitness == pytest.approx(0.2) and s.loss == pytest.approx(-0.2)
    fell = score([_ok(0.5, falls=1), _ok(0.5)])
    assert not fell.feasible and fell.violation == 1.0 and fell.loss == INFEASIBLE + 1.0
    unstable = score([_ok(0.5, margin=-0.004)])
    assert unstable.violation == pytest.approx(0.4) and unstable.loss > s.loss
    # every infeasible point ranks below every feasible one; the less violating above the more
    assert score([_ok(-0.3)]).loss < unstable.loss < fell.loss
    assert score([{'error': 'boom'}]).loss > fell.loss
    # speed and margin objectives
    assert score([_ok(0.4)], 'speed').fitness == pytest.approx(0.2)
    m = score([_ok(0.05, margin=0.03)], 'margin', min_distance=0.1)
    assert m.fitness == pytest.approx(0.03) and m.violation == pytest.approx(5.0)
    with pytest.raises(ValueError):
        score([_ok()], 'fastest')


def test_seed_lists():
    assert seed_list('0') == [0]
    assert seed_list('1000-1003') == [1000, 1001, 1002, 1003]
    assert seed_list('0, 10-11') == [0, 10, 11]
    for bad in ('', 'x', '5-3', '-1'):
        with pytest.raises(argparse.ArgumentTypeError):
            seed_list(bad)


def test_journal_drops_a_torn_last_line_and_keeps_the_rest(tmp_path):
    path = tmp_path / 'j.jsonl'
    j = Journal(path)
    j.append({'a': 1})
    j.append({'a': 2})
    j.close()
    with open(path, 'a') as f:
        f.write('{"a": 3, "res')              # the process died mid-write
    j = Journal(path)
    assert [r['a'] for r in j] == [1, 2] and j.dropped == 1
    j.append({'a': 4})
    j.close()
    assert [json.loads(line)['a'] for line in path.read_text().splitlines()] == [1, 2, 4]
    path.write_text('not json\n')
    with pytest.raises(ValueError, match='not a journal line'):
        Journal(path)


def test_a_walk_the_controller_refuses_is_an_error_result_not_an_exception():
    out = run({'parameters': {**THESIS_BEST, 'stride_length': 0.12, 'foot_height': 0.08},
               'physics': 'kinematic', 'terrain': 'flat', 'seed': 0, 'cycles': 5})
    assert 'refused by gait_controller' in out['error'] and 'distance' not in out


def test_a_walk_on_the_kinematic_body_gives_its_metrics():
    out = run({'parameters': {**THESIS_BEST, 'rate_hz': 20.0}, 'physics': 'kinematic', 'terrain': 'flat',
               'seed': 0, 'cycles': 12})
    assert 'error' not in out, out
    # a study's walk, whose parameters the study checked already, is the same walk
    again = run({'parameters': {**THESIS_BEST, 'rate_hz': 20.0}, 'physics': 'kinematic', 'terrain': 'flat',
                 'seed': 0, 'cycles': 12, 'checked': True})
    same = lambda r: {k: v for k, v in r.items() if k not in ('wall', 'cpu', 'worker')}  # noqa: E731
    assert same(again) == same(out)
    assert 0.0 < out['distance'] <= 12 * 0.006 + 1e-9 and out['falls'] == 0
    assert out['min_margin'] > 0.0 and out['sim_time'] == 12 / 20.0 and out['cpu'] > 0.0


def test_study_config_is_validated():
    StudyConfig(**TINY).validate()
    for bad in (dict(swarm=0), dict(physics='webots'), dict(objective='x'), dict(seeds=[]),
                dict(holdout_seeds=[0]), dict(optimizer='NoSuchOptimizer'), dict(rate_hz=500.0),
                dict(space='legs')):
        with pytest.raises((StudyError, ValueError)):
            StudyConfig(**{**TINY, **bad}).validate()


def _strip(records):
    """Journal records without what depends on the run (wall time, worker)."""
    out = []
    for r in records:
        res = {k: v for k, v in r['result'].items() if k not in ('wall', 'cpu', 'worker')}
        out.append({**r, 'result': res})
    return out


def test_tiny_study_end_to_end_and_resume_from_a_journal_cut_short(tmp_path):
    a = Study.create(tmp_path / 'a', StudyConfig(**TINY))
    summary = a.run(SerialBackend())
    a.close()
    recs = [json.loads(line) for line in (tmp_path / 'a' / JOURNAL).read_text().splitlines()]
    tune = [r for r in recs if r['kind'] == 'tune']
    assert len(tune) == 2 * 3 * 2                       # pso + random, 3 x 2 candidates, 1 seed
    assert {r['opt'] for r in tune} == {'pso', 'random'}
    assert all(FREE.point(r['point']) for r in tune)
    held = [r for r in recs if r['kind'] == 'holdout']
    assert {r['set'] for r in held} == {'thesis', 'defaults', 'tuned', 'random'}
    assert {r['seed'] for r in held} == {1000, 1001}
    # the summary: convergence per iteration, the best, the comparison, the verdict
    pso = summary['optimisers']['pso']
    assert [g['gen'] for g in pso['iterations']] == [0, 1]
    bests = [g['best'] for g in pso['iterations']]
    assert bests[1] >= bests[0]                         # best so far never gets worse
    assert all(0.0 < g['spread'] < 0.6 for g in pso['iterations'])
    best = pso['best']
    assert best['fitness'] == pso['iterations'][-1]['best'] and best['feasible']
    comp = summary['comparison']
    assert comp['tuned']['parameters']['rate_hz'] == 20.0
    assert comp['thesis']['parameters']['max_restrictedness'] == 0.95
    assert isinstance(summary['verdict']['beat'], bool) and summary['verdict']['text']
    assert comp['thesis']['seed_invariant']             # kinematic on flat: seeds change nothing
    assert 'seed changes nothing' in summary['verdict']['text']
    # outputs
    files = tune_report.write_outputs(tmp_path / 'a', a.config, FREE, summary, {'note': 'test'})
    names = {f.name for f in files}
    assert names == {'best_params.yaml', 'report.md', 'report.json', 'convergence.png'}
    import yaml
    doc = yaml.safe_load((tmp_path / 'a' / 'best_params.yaml').read_text())
    params = doc[tune_report.NODE_KEY]['ros__parameters']
    assert params['gait'] == 'free' and refusal({k: v for k, v in params.items()}) is None
    assert params['max_linear_speed'] >= params['step_length'] * params['rate_hz'] - 1e-9
    assert params['max_linear_speed'] >= ControllerConfig().max_linear_speed
    md = (tmp_path / 'a' / 'report.md').read_text()
    assert "thesis' best set" in md and '| 2 |' in md and summary['verdict']['text'] in md
    data = json.loads((tmp_path / 'a' / 'report.json').read_text())
    assert data['verdict']['beat'] == summary['verdict']['beat']
    assert (tmp_path / 'a' / 'convergence.png').read_bytes()[:4] == b'\x89PNG'

    # b: the same study, its journal cut after 5 walks (and a torn 6th line) -> resumed
    (tmp_path / 'b').mkdir()
    shutil.copy(tmp_path / 'a' / STATE, tmp_path / 'b' / STATE)
    lines = (tmp_path / 'a' / JOURNAL).read_text().splitlines(keepends=True)
    (tmp_path / 'b' / JOURNAL).write_text(''.join(lines[:5]) + lines[5][:40])
    b = Study.open(tmp_path / 'b')
    b.run(SerialBackend())
    b.close()
    assert b.walks_run == len(recs) - 5                 # the 5 saved walks were not run again
    recs_b = [json.loads(line) for line in (tmp_path / 'b' / JOURNAL).read_text().splitlines()]
    assert recs_b[:5] == recs[:5]
    key = lambda r: json.dumps({k: v for k, v in r.items() if k != 'result'}, sort_keys=True)  # noqa: E731
    assert sorted(_strip(recs_b), key=key) == sorted(_strip(recs), key=key)

    # a journal of another configuration is refused, not mixed in
    (tmp_path / 'c').mkdir()
    state = json.loads((tmp_path / 'a' / STATE).read_text())
    state['config']['seed'] = 6
    (tmp_path / 'c' / STATE).write_text(json.dumps(state))
    (tmp_path / 'c' / JOURNAL).write_text(''.join(lines[:3]))
    c = Study.open(tmp_path / 'c')
    with pytest.raises(StudyError, match='another configuration'):
        c.run(SerialBackend())
    c.close()
    with pytest.raises(StudyError, match='holds a study already'):
        Study.create(tmp_path / 'a', StudyConfig(**TINY))
    with pytest.raises(StudyError, match='no study'):
        Study.open(tmp_path / 'nothing')
    assert math.isfinite(best['fitness'])


class _Recording(SerialBackend):
    """The serial backend (walks run in the order submitted, as a pool's queue runs them), noting
    how many walks are queued each time the study waits for one."""

    def __init__(self):
        super().__init__()
        self.queued: list[int] = []

    def first_completed(self, handles):
        self.queued.append(len(handles))
        return super().first_completed(handles)


class _Shuffled(_Recording):
    """Walks that finish in a seeded random order, as a loaded pool's or a cluster's may."""

    def __init__(self, seed: int):
        super().__init__()
        self._rng = random.Random(seed)

    def first_completed(self, handles):
        self.queued.append(len(handles))
        return SerialBackend.first_completed(self, [self._rng.choice(list(handles))])


def test_the_loop_keeps_a_swarm_of_walks_queued_and_its_order_of_finishing_changes_nothing(tmp_path):
    cfg = dict(TINY, swarm=4, iterations=3, holdout_seeds=[1000])
    runs = {}
    for name, backend in (('fifo', _Recording()), ('shuffled1', _Shuffled(1)), ('shuffled2', _Shuffled(2))):
        study = Study.create(tmp_path / name, StudyConfig(**cfg))
        summary = study.run(backend)
        study.close()
        recs = [json.loads(line) for line in (tmp_path / name / JOURNAL).read_text().splitlines()]
        runs[name] = (backend, summary, recs)
    fifo, summary, recs = runs['fifo']
    # no barrier between iterations: each told candidate is followed by the ask of the one an
    # iteration later, so 2 optimisers x 4 candidates stay queued until the budget runs out
    # (16 asks after the first 8), then the queue drains
    assert fifo.queued == [8] * 17 + [7, 6, 5, 4, 3, 2, 1]
    # the candidates, their walks and the summary do not depend on which walk finished first
    key = lambda r: json.dumps({k: v for k, v in r.items() if k != 'result'}, sort_keys=True)  # noqa: E731
    for name in ('shuffled1', 'shuffled2'):
        backend, other, recs_o = runs[name]
        assert min(backend.queued) < 8                      # they did finish out of order
        assert sorted(_strip(recs_o), key=key) == sorted(_strip(recs), key=key)
        best = lambda sm: {k: v for k, v in sm['optimisers']['pso']['best'].items()  # noqa: E731
                           if k not in ('wall', 'cpu', 'worker')}
        assert best(other) == best(summary)
        assert [g['best'] for g in other['optimisers']['pso']['iterations']] == \
            [g['best'] for g in summary['optimisers']['pso']['iterations']]
    pso = [r for r in recs if r['kind'] == 'tune' and r['opt'] == 'pso']
    assert sorted(r['index'] for r in pso) == list(range(12))
    assert all(r['gen'] == r['index'] // 4 for r in pso)


@pytest.mark.parametrize('fmt, reason', [(1, 'generation-at-a-time loop'),
                                          (2, 'search over nevergrad scalars and choices')])
def test_a_study_of_an_earlier_format_is_refused_with_the_reason(tmp_path, fmt, reason):
    Study.create(tmp_path / 'old', StudyConfig(**TINY)).close()
    state = json.loads((tmp_path / 'old' / STATE).read_text())
    state['format'] = fmt
    (tmp_path / 'old' / STATE).write_text(json.dumps(state))
    with pytest.raises(StudyError, match=reason):
        Study.open(tmp_path / 'old')


@pytest.mark.parametrize('optimizer', ['cma', 'de', 'TwoPointsDE'])
def test_other_optimisers_run_the_same_loop(tmp_path, optimizer):
    cfg = StudyConfig(**{**TINY, 'optimizer': optimizer, 'swarm': 4, 'iterations': 2, 'baseline': False,
                         'holdout_seeds': [1000]})
    study = Study.create(tmp_path / optimizer, cfg)
    summary = study.run(SerialBackend())
    study.close()
    opt = summary['optimisers'][cfg.labels[0]]
    assert opt['candidates'] == 8 and len(opt['iterations']) == 2
    assert opt['best'] is not None and 'tuned' in summary['comparison']
