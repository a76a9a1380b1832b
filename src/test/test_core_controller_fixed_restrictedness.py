"""GaitState.restrictedness for the fixed gaits (INTERFACE: "fixed gaits may report it too"):
the controller reports each leg's total R (Eq. 13) of the joint angles it commands, with the free
gait's parameter table and smoothing, for tripod, ripple and wave (no ROS)."""
from dataclasses import replace

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.kinematics import inverse_kinematics
from tigerbug.restrictedness import LegReadings, Restrictedness
from tigerbug_testing import standing_controller

DT = 1.0 / 50.0


@pytest.mark.parametrize('gait', ['tripod', 'ripple', 'wave'])
@pytest.mark.parametrize('pose', [None, BodyPose(y=0.01, roll=0.06, pitch=-0.04)], ids=['level', 'posed'])
def test_fixed_gait_reports_eq13_of_the_commanded_angles(gait, pose):
    c, t = standing_controller(gait)
    out = c.tick(t)
    np.testing.assert_allclose(out.restrictedness, 0.4, atol=1e-9)        # 4 x 0.1 at home
    if pose is not None:
        c.set_body_pose(pose)
    model = Restrictedness()                       # the thesis' table, smoothing 0.1
    outs = [out]
    for _i in range(500):
        t += DT
        c.set_cmd_vel(0.08, 0.02, 0.15, t)
        outs.append(c.tick(t))
    walking = [o for o in outs if o.state == 'walking']
    assert len(walking) > 400 and any(o.modes.any() for o in walking)
    for a, b in zip(outs, outs[1:]):
        if b.state != 'walking':
            continue
        np.testing.assert_allclose(inverse_kinematics(b.feet_body).angles, b.angles, atol=1e-12)
        want = model.evaluate(LegReadings(b.feet, b.angles, b.feet - a.feet, b.modes)).total
        np.testing.assert_allclose(b.restrictedness, want, atol=1e-12)
    r = np.array([o.restrictedness for o in walking])
    assert r.min() >= 0.4 - 1e-9
    assert r.max() > 0.5                  # it follows the legs through their strokes
    assert np.ptp(r, axis=0).min() > 0.02   # every leg's


def test_fixed_gait_restrictedness_follows_the_smoothing_parameter():
    c, t = standing_controller('ripple')
    cfg = c.config
    c.configure(replace(cfg, gait_params=replace(cfg.gait_params, smoothing=0.4)))
    out = c.tick(t + DT)
    np.testing.assert_allclose(out.restrictedness, 1.6, atol=1e-9)        # 4 x 0.4 standing


def test_the_free_gait_keeps_its_own_restrictedness():
    c, t = standing_controller('free')
    for _ in range(100):
        t += DT
        c.set_cmd_vel(0.1, 0.0, 0.0, t)
        out = c.tick(t)
        np.testing.assert_array_equal(out.restrictedness, c.gait.restrictedness_values)
