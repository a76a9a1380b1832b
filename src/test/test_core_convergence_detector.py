"""Convergence detection (thesis 5.4.1): the periodic pattern of the leg modes is recognised once
it has repeated at least four times in a row, and named (tripod, wave, ripple, ...)."""
import numpy as np
import pytest

from tigerbug.convergence import (ConvergenceDetector, classify, detect, mode_mask,
                                  settled_pattern)
from tigerbug.gait.base import BodyStep, GaitParams
from tigerbug.gait.periodic import PATTERNS, PeriodicGait
from tigerbug.workspace import home_feet


def modes_of(*legs):
    m = np.zeros(6, dtype=np.uint8)
    for k in legs:
        m[k - 1] = 1
    return m


def run(states, cycles_each, repeats):
    """A mode history: ``states`` (lists of legs in the air) ``repeats`` times, each state lasting
    ``cycles_each`` cycles (an int or a list of the same length as ``states``)."""
    durations = cycles_each if isinstance(cycles_each, list) else [cycles_each] * len(states)
    out = []
    for _ in range(repeats):
        for legs, n in zip(states, durations):
            out += [modes_of(*legs)] * n
    return out


TRIPOD = [(1, 3, 5), (), (2, 4, 6), ()]
WAVE = [(1,), (2,), (3,), (4,), (5,), (6,)]


def test_classify():
    m = lambda *legs: mode_mask(modes_of(*legs))   # noqa: E731
    assert classify((m(1, 3, 5), m(2, 4, 6))) == 'tripod'
    assert classify((m(1, 3, 5), 0, m(2, 4, 6), 0)) == 'tripod'
    assert classify((m(1), m(1, 3), m(1, 3, 5), m(3, 5), 0, m(2, 4, 6))) == 'tripod'   # staggered lifts
    assert classify(tuple(m(k) for k in (1, 2, 3, 4, 5, 6))) == 'wave'
    assert classify((m(1, 4), m(2, 5), m(3, 6))) == 'ripple'
    assert classify((m(1), m(1, 3), m(3), m(3, 5), m(5, 2), m(2), m(2, 6), m(6, 4), m(4))) == 'ripple'
    assert classify((m(1, 3), m(2, 4, 6), m(5), m(2, 4, 6))) == 'periodic'             # 2,4,6 twice
    assert classify((m(1, 3, 5), 0)) == ''                                              # 2,4,6 never step
    assert classify((0,)) == ''


def test_tripod_recognised_after_four_repetitions_not_three():
    hist = run(TRIPOD, [11, 1, 11, 1], 3)
    det = ConvergenceDetector()
    for m in hist:
        det.update(m)
    assert det.pattern is None                              # three periods only
    for m in run(TRIPOD, [11, 1, 11, 1], 2):
        det.update(m)
    p = det.pattern
    assert p is not None and p.name == 'tripod'
    assert p.onset == 0 and p.cycles == 24
    # recognised when the fourth period had completed (the first state of the fifth began)
    assert p.detected_at == 4 * 24
    assert 'tripod' in p.describe()


def test_onset_after_a_messy_start_and_wave():
    messy = run([(1,), (2, 5), (4,), (3, 6)], [5, 7, 3, 9], 1)
    hist = messy + run(WAVE, 6, 6)
    p = detect(hist)
    assert p.name == 'wave'
    assert p.onset == len(messy)
    off = settled_pattern(np.array(hist))
    assert (off.name, off.onset) == ('wave', len(messy))


def test_durations_do_not_matter_and_an_all_stance_start_is_not_convergence():
    # the same support sequence at a changing pace (the body slowing down) is the same pattern
    hist = [modes_of()] * 30
    for n in (12, 12, 9, 14, 12, 10, 12, 12):
        hist += [modes_of(1, 3, 5)] * n + [modes_of()] + [modes_of(2, 4, 6)] * n + [modes_of()]
    p = settled_pattern(np.array(hist))
    assert p.name == 'tripod'
    assert p.onset == 30                      # the first swing, not the all-stance start


def test_pattern_lost_when_the_legs_change_pattern():
    det = ConvergenceDetector()
    for m in run(TRIPOD, 6, 5):
        det.update(m)
    assert det.name == 'tripod'
    for m in run(WAVE, 4, 2):
        det.update(m)
    assert det.pattern is None or det.name != 'tripod'
    for m in run(WAVE, 4, 4):
        det.update(m)
    assert det.name == 'wave'
    det.reset()
    assert det.name == ''


def test_fixed_gaits_are_recognised_by_name():
    """The periodic fixed gaits, stepped for a while, are recognised as themselves."""
    p = GaitParams(step_length=0.005)
    for name in ('tripod', 'ripple', 'wave'):
        g = PeriodicGait(PATTERNS[name], home_feet(), np.zeros(6, dtype=np.uint8), p)
        det = ConvergenceDetector()
        for _ in range(1500):
            det.update(g.step(BodyStep(0.004, 0.0, 0.0)).modes)
        assert det.name == name, (name, det.pattern)


def test_bad_input():
    with pytest.raises(ValueError):
        ConvergenceDetector(repeats=1)
    with pytest.raises(ValueError):
        settled_pattern(np.zeros((10, 5)))
    assert settled_pattern(np.zeros((10, 6))) is None
