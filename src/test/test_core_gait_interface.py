"""The gait interface (tigerbug.gait.base.Gait): every registered gait has all of it; a cycle is
a pure transition plus an explicit commit."""
import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.gait import gait_names, make_gait
from tigerbug.gait.base import STANCE, BodyStep, Gait, GaitParams
from tigerbug.workspace import home_feet

GROUND = -0.106
FWD = BodyStep(0.003, 0.001, 0.004)


def _walked(name):
    g = make_gait(name, home_feet(ground_z=GROUND), np.zeros(6, np.uint8), GaitParams(), ground_z=GROUND)
    for _ in range(15):
        g.step(FWD)
    return g


@pytest.mark.parametrize('name', gait_names())
def test_every_gait_has_the_whole_interface(name):
    g = _walked(name)
    assert isinstance(g, Gait)
    assert g.name == name and g.cycle == 15 and isinstance(g.reports_restrictedness, bool)
    assert g.feet.shape == (6, 3) and g.modes.shape == (6,) and g.max_travel_per_cycle() > 0.0
    assert g.walking and isinstance(g.pattern_name, str) and isinstance(g.converged_cycle, int)
    assert g.body_moved == FWD


@pytest.mark.parametrize('name', gait_names())
def test_transition_is_pure_and_commit_takes_exactly_it(name):
    g, twin = _walked(name), _walked(name)
    before = (g.feet, g.modes, g.cycle, g.body_moved)
    pose = BodyPose(roll=0.05)
    slow = g.transition(BodyStep(0.001, 0.0, 0.0), FWD, pose)
    fast = g.transition(FWD, FWD, pose)
    after = (g.feet, g.modes, g.cycle, g.body_moved)
    for a, b in zip(before, after):
        np.testing.assert_array_equal(a, b)
    out = g.commit(fast)
    assert out is fast.output and g.cycle == 16 and g.body_moved == FWD
    np.testing.assert_array_equal(g.feet, fast.output.feet)
    with pytest.raises(ValueError):
        g.commit(slow)                      # computed from the state before: stale now
    with pytest.raises(ValueError):
        twin.commit(g.transition(FWD))      # another gait's transition
    twin.posture = pose
    ref = twin.step(FWD)                    # step = commit(transition(.., posture))
    np.testing.assert_array_equal(ref.feet, out.feet)
    np.testing.assert_array_equal(ref.modes, out.modes)
    np.testing.assert_array_equal(ref.restrictedness, out.restrictedness)
    assert np.all(out.feet[out.modes == STANCE, 2] == GROUND)
