"""The gait controller hands the free gait the body posture it applies (``FreeGait.posture``,
the rate-limited posture blended as the IK uses it): the free gait's restrictedness (Eq. 13) is that
of the joint angles really commanded under the posture, not of the un-posed feet (no ROS)."""
import math

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.kinematics import inverse_kinematics
from tigerbug.restrictedness import LegReadings, Restrictedness
from tigerbug_testing import standing_controller

DT = 1.0 / 50.0


def eq13(feet, angles, motion, modes):
    """Eq. 13 of the thesis' table (joints and neighbour distances) at smoothing 0.1."""
    return Restrictedness().evaluate(LegReadings(feet, angles, motion, modes)).total


@pytest.mark.parametrize('pose', [BodyPose(y=0.02), BodyPose(roll=math.radians(5.0))],
                         ids=['shifted 20 mm in y', 'rolled 5 deg'])
def test_free_gait_restrictedness_reads_the_posed_joint_angles(pose):
    c, t = standing_controller('free')
    c.set_body_pose(pose)
    outs = []
    for i in range(400):                # ~0.5 s to reach the posture standing, then walk
        if i >= 40:
            c.set_cmd_vel(0.1, 0.0, 0.0, t)
        outs.append(c.tick(t))
        t += DT
    assert outs[30].feet_body[0] == pytest.approx(pose.feet_in_body(outs[30].feet)[0], abs=1e-9)
    assert any(o.modes.any() for o in outs) and outs[-1].state == 'walking'
    gaps = []
    for a, b in zip(outs[30:], outs[31:]):
        posed = inverse_kinematics(b.feet_body).angles
        np.testing.assert_allclose(posed, b.angles, atol=1e-12)          # what was commanded
        motion = b.feet - a.feet                                         # the move of this cycle
        want = eq13(b.feet, posed, motion, b.modes)
        np.testing.assert_allclose(b.restrictedness, want, atol=1e-9)
        unposed = eq13(b.feet, inverse_kinematics(b.feet).angles, motion, b.modes)
        gaps.append(float(np.abs(unposed - want).max()))
    # the posture matters: the neutral feet's angles would give a clearly different R
    assert np.median(gaps) > 0.02, np.median(gaps)


@pytest.mark.parametrize('pose, cmd', [
    (BodyPose(pitch=-0.17), (0.02, 0.0, 0.05)),
    (BodyPose(pitch=-0.17), (0.03, 0.0, -0.1)),
    (BodyPose(roll=0.17), (0.0, 0.04, 0.0)),
], ids=['pitched, arc left', 'pitched, arc right', 'rolled, sideways'])
def test_free_gait_walks_on_under_a_strong_posture(pose, cmd):
    """Under a posture of ~10 deg the legs' workspaces move: the free gait lands its swings where
    the leg can reach under that posture, so the walk never stalls on a foot that cannot come
    down (without that, these walks froze: the controller held the last pose for good)."""
    c, t = standing_controller('free')
    c.set_body_pose(pose)
    held = 0
    landings = 0
    last = c.tick(t)
    for _ in range(600):
        t += DT
        c.set_cmd_vel(*cmd, t)
        out = c.tick(t)
        held += out.held
        landed = (last.modes == 1) & (out.modes == 0)
        if landed.any():
            landings += int(landed.sum())
            assert inverse_kinematics(out.feet_body).reachable[landed].all()
        last = out
    assert held == 0
    assert landings >= 12                        # every leg stepped, more than once
