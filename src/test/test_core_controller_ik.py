"""The walk's IK (tigerbug.kinematics.walk_ik): closed form or the thesis' differential IK (Eq. 8,
3.2.4) re-homed every ``rehome_every`` cycles (3.3) -- one routine, used by the walk runner and by
the gait controller (``ik``, ``rehome_every``; no ROS)."""
import numpy as np
import pytest

from tigerbug.controller import ControllerConfig, validate_config
from tigerbug.experiment import run_walk
from tigerbug.gait.base import BodyStep, GaitParams
from tigerbug.kinematics import differential_ik, foot_positions, inverse_kinematics, walk_ik
from tigerbug.workspace import home_feet
from tigerbug_testing import standing_controller

DT = 1.0 / 50.0
HOME = home_feet()


def test_walk_ik_closed_differential_and_rehoming():
    q0 = inverse_kinematics(HOME).angles
    moved = HOME + np.array([0.004, -0.002, 0.001])
    closed = walk_ik(moved)
    np.testing.assert_array_equal(closed.angles, inverse_kinematics(moved).angles)
    diff = walk_ik(moved, 'differential', q0, HOME, cycle=0)
    np.testing.assert_array_equal(diff.angles, differential_ik(q0, moved - HOME))
    assert diff.reachable.all() and 0 < diff.error.max() < 1e-4          # Eq. 8's first-order error
    np.testing.assert_allclose(diff.error, np.linalg.norm(foot_positions(diff.angles) - moved, axis=1))
    # re-homed in every cycle with (cycle + 1) % rehome_every == 0, and without last angles
    np.testing.assert_array_equal(walk_ik(moved, 'differential', q0, HOME, 9, 10).angles, closed.angles)
    assert not np.array_equal(walk_ik(moved, 'differential', q0, HOME, 8, 10).angles, closed.angles)
    np.testing.assert_array_equal(walk_ik(moved, 'differential').angles, closed.angles)
    # a singular Jacobian (a leg stretched straight, theta3 = 0) re-homes that cycle
    stretched = np.tile([0.0, 0.0, -np.pi / 2], (6, 1))
    out = walk_ik(moved, 'differential', stretched, foot_positions(stretched))
    np.testing.assert_array_equal(out.angles, closed.angles)
    with pytest.raises(ValueError):
        walk_ik(moved, 'jacobian')
    with pytest.raises(ValueError):
        walk_ik(moved, 'differential', q0, HOME, 0, -1)


def walk(c, t, cycles, cmd=(0.08, 0.0, 0.2)):
    outs = []
    for _ in range(cycles):
        t += DT
        c.set_cmd_vel(*cmd, t)
        outs.append(c.tick(t))
    return outs


@pytest.mark.parametrize('gait', ['tripod', 'free'])
def test_controller_walks_with_the_differential_ik(gait):
    """ik:=differential: every walking cycle's angles are Eq. 8 from the angles last commanded
    by the feet's move, except in the re-homing cycles, where they are the closed form's; the
    error stays small and is removed by each re-homing; without re-homing it accumulates."""
    c, t = standing_controller(gait, ik='differential', rehome_every=25)
    outs = walk(c, t, 300)
    assert outs[-1].state == 'walking' and not any(o.held for o in outs)
    rehomed = differential = 0
    for a, b in zip(outs, outs[1:]):
        closed = inverse_kinematics(b.feet_body).angles
        if b.cycle % 25 == 0:
            np.testing.assert_allclose(b.angles, closed, atol=1e-12)
            rehomed += 1
        else:
            np.testing.assert_allclose(b.angles, differential_ik(a.angles, b.feet_body - a.feet_body), atol=1e-12)
            differential += 1
        err = np.linalg.norm(foot_positions(b.angles) - b.feet_body, axis=1).max()
        assert err < 0.0025, (b.cycle, err)     # a swing shortened by a wait for a touchdown: 2.0 mm
    assert rehomed >= 10 and differential > 200
    drift_closed = max(np.linalg.norm(foot_positions(o.angles) - o.feet_body, axis=1).max() for o in outs)
    c, t = standing_controller(gait, ik='differential')
    never = walk(c, t, 300)
    drift_never = max(np.linalg.norm(foot_positions(o.angles) - o.feet_body, axis=1).max() for o in never)
    assert drift_never > drift_closed
    c, t = standing_controller(gait)
    exact = walk(c, t, 50)
    assert max(np.linalg.norm(foot_positions(o.angles) - o.feet_body, axis=1).max() for o in exact) < 1e-9


def test_ik_configuration_is_validated():
    assert validate_config(ControllerConfig(ik='differential', rehome_every=10)) is None
    assert 'ik' in validate_config(ControllerConfig(ik='jacobian'))
    assert 'rehome_every' in validate_config(ControllerConfig(ik='differential', rehome_every=-1))
    assert 'rehome_every' in validate_config(ControllerConfig(ik='differential', rehome_every=2.5))


def test_the_runner_uses_the_same_ik():
    """run_walk's differential IK is walk_ik: its angles per cycle are Eq. 8 from the last ones."""
    p = GaitParams(step_length=0.005)
    r = run_walk('tripod', p, BodyStep(0.005, 0.0, 0.0), 60, physics='kinematic', ik='differential',
                 rehome_every=20)
    q = r.traces['angles']
    assert q.shape == (60, 6, 3) and np.isfinite(q).all()
    closed = run_walk('tripod', p, BodyStep(0.005, 0.0, 0.0), 60, physics='kinematic')
    gap = np.abs(q - closed.traces['angles']).max(axis=(1, 2))
    assert gap[19] < 1e-12 and gap[39] < 1e-12 and gap[18] > 0
