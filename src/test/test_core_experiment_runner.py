"""The headless walk runner (tigerbug.experiment.run_walk): deterministic, picklable, measures
what it claims (distance from the body, recognition under both readings of a repetition)."""
import math
import pickle
from dataclasses import replace

import numpy as np
import pytest

from tigerbug.experiment import Velocity, run_walk, run_walks
from tigerbug.gait.base import BodyStep, GaitParams

P = GaitParams(step_length=0.005)


def test_same_arguments_same_walk():
    kw = dict(gait='free', params=P, command=BodyStep(0.0, 0.005, 0.0), cycles=120,
              start=(1, 0, 0, 1, 1, 0))
    a, b = run_walk(**kw), run_walk(**kw)
    assert a.displacement == b.displacement and a.support_sequence == b.support_sequence
    assert a.onset == b.onset and a.slip == b.slip
    for k in a.traces:
        np.testing.assert_array_equal(a.traces[k], b.traces[k])


@pytest.mark.parametrize('physics', ['mujoco', 'kinematic'])
def test_a_reused_body_and_rise_give_the_walk_of_a_fresh_body_bit_for_bit(physics):
    from tigerbug.experiment.runner import forget_bodies
    kw = dict(gait='free', command=BodyStep(0.004, 0.0, 0.0), cycles=40, physics=physics, seed=2,
              terrain='slope', body_options={'pitch': 0.05}, stand_time=0.3, hold_time=0.3)

    def walk(**more):
        r = run_walk(**{**kw, **more})
        return r.as_dict() | {'wall_time': 0.0}, r.traces
    forget_bodies()
    fresh, fresh_traces = walk()                        # a new body, its rise simulated
    other, _ = walk(params=GaitParams(step_length=0.002))   # the same body, another gait
    forget_bodies()
    other_fresh, _ = walk(params=GaitParams(step_length=0.002))
    again, again_traces = walk()                        # the kept body, the kept rise restored
    assert other == other_fresh and again == fresh
    for k in fresh_traces:
        np.testing.assert_array_equal(again_traces[k], fresh_traces[k])
    assert walk(body_options={'pitch': 0.1})[0] != fresh    # another body is not mixed up


def test_result_pickles_and_walks_run_in_worker_processes():
    walks = [dict(gait='free', params=P, command=BodyStep(0.005, 0.0, 0.0), cycles=60, physics='none',
                  start=s, traces=False) for s in ((0,) * 6, (1, 0, 1, 0, 1, 0))]
    here = run_walks(walks)
    there = run_walks(walks, workers=2)
    assert [r.support_sequence for r in here] == [r.support_sequence for r in there]
    r = pickle.loads(pickle.dumps(here[1]))
    assert r.support_sequence == here[1].support_sequence


def test_tripod_walks_its_nominal_distance_on_the_kinematic_body():
    r = run_walk('tripod', P, Velocity(0.1, 0.0, 0.0), cycles=200, rate_hz=20.0)
    # 0.1 m/s at 20 Hz = 5 mm a cycle; the fixed tripod neither waits nor drags a foot
    assert r.falls == 0 and r.dragged == 0
    assert r.displacement[0] == pytest.approx(200 * 0.005, rel=0.02)
    assert abs(r.displacement[1]) < 0.005 and r.min_margin > 0.0
    assert r.pattern == 'tripod'
    assert r.efficiency(0.005) == pytest.approx(r.distance / 1.0)


def test_free_gait_recognition_both_readings():
    r = run_walk('free', P, BodyStep(0.0, 0.005, 0.0), cycles=300, physics='none')
    assert r.pattern == 'tripod' and r.period_cycles == 24
    # the 4th whole period completes 2 periods after the 4th tripod step (the 2nd period)
    assert r.recognised_cycle - r.recognised_step_cycle == 2 * r.period_cycles
    # start_in_step: from the first lift (onset 0), a half step (6 cycles) and a whole swing, then
    # three periods of 24
    assert r.onset == 0 and r.recognised_cycle == 6 + 12 + 3 * 24
    # no body: the distance is exactly what the gait moved the body
    assert r.distance == pytest.approx(r.fed)
    # the restrictedness rules alone: every period is a whole one (the onset is the first lift;
    # the unit may open with the one all-stance cycle before it)
    alone = replace(P, free_rules=replace(P.free_rules, start_in_step=False, follow_landing=False))
    r = run_walk('free', alone, BodyStep(0.0, 0.005, 0.0), cycles=300, physics='none')
    assert r.pattern == 'tripod' and r.period_cycles == 24 and r.onset > 0
    assert r.recognised_cycle - r.recognised_step_cycle == 2 * r.period_cycles
    assert abs(r.onset + 4 * r.period_cycles - r.recognised_cycle) <= 1


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        run_walk(physics='bullet')
    with pytest.raises(ValueError):
        run_walk(command=BodyStep(math.nan, 0.0, 0.0))
    with pytest.raises(ValueError):
        run_walk(start_reading='sideways')
    with pytest.raises(ValueError):
        run_walk(cycles=-1)
