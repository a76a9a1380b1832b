"""The body follows the ground (issue 12): its height and attitude track the plane of the
supporting feet (``tigerbug.posture.follow_target`` / ``GroundFollower``, in the gait controller's
core), within the rate limits, with body_pose on top; on flat ground a no-op (no ROS)."""
import math

import numpy as np
import pytest

from tigerbug.body import NEUTRAL, BodyPose
from tigerbug.gait import GAITS, PATTERNS, PeriodicGait
from tigerbug.gait.base import STANCE
from tigerbug.posture import FOLLOW_MAX_TILT, GroundFollower, follow_target, support_plane
from tigerbug.workspace import STANDING_HEIGHT, home_feet
from tigerbug_testing import standing_controller

G = -STANDING_HEIGHT
ALL = np.ones(6, dtype=bool)


def on_plane(c, a, b):
    feet = home_feet(ground_z=G)
    feet[:, 2] = G + c + a * feet[:, 0] + b * feet[:, 1]
    return feet


def test_flat_ground_and_blind_stance_feet_are_a_no_op():
    feet = home_feet(ground_z=G)
    assert follow_target(feet, ALL, G) == NEUTRAL
    # legs in the air do not count: only the supporting feet make the plane
    feet[[0, 2, 4], 2] += 0.03
    assert follow_target(feet, np.array([0, 1, 0, 1, 0, 1], dtype=bool), G) == NEUTRAL
    assert follow_target(feet, np.zeros(6, dtype=bool), G) == NEUTRAL
    f = GroundFollower()
    p = BodyPose(0.01, 0.0, 0.0, 0.05, 0.0, 0.0)
    f.update(home_feet(ground_z=G), ALL, G, 0.02)
    assert f.pose == NEUTRAL and f.posture(p) is p          # exactly the posture given


@pytest.mark.parametrize('c, a, b', [(0.02, 0.0, 0.0), (-0.015, 0.0, 0.0), (0.0, 0.1, 0.0), (0.0, 0.0, -0.12),
                                     (0.01, -0.08, 0.05)],
                         ids=['20 mm up', '15 mm down', 'rising ahead', 'falling left', 'both'])
def test_the_body_stands_at_its_height_above_and_parallel_to_the_plane(c, a, b):
    feet = on_plane(c, a, b)
    assert support_plane(feet, ALL) == pytest.approx((G + c, a, b), abs=1e-12)
    pose = follow_target(feet, ALL, G)
    assert pose.z == pytest.approx(c) and pose.x == 0.0 and pose.y == 0.0 and pose.yaw == 0.0
    body = pose.feet_in_body(feet)
    # every foot at the same depth below the posed body: the body is parallel to the plane
    assert np.ptp(body[:, 2]) < 1e-9
    # ... at the standing height measured along the plane's normal from the plane under the body
    assert body[0, 2] == pytest.approx(G / math.sqrt(1 + a * a + b * b), abs=1e-9)
    # uphill ahead (a > 0): nose up (negative pitch about y); rising to the left (b > 0): roll left up
    assert pose.pitch == pytest.approx(-math.atan(a), abs=1e-12)
    assert pose.roll == pytest.approx(math.asin(b / math.sqrt(1 + a * a + b * b)), abs=1e-12)


def test_three_feet_make_a_plane_two_do_not_and_the_tilt_is_bounded():
    feet = on_plane(0.0, 0.1, 0.0)
    tri = np.array([1, 0, 1, 0, 1, 0], dtype=bool)
    assert follow_target(feet, tri, G).pitch == pytest.approx(-math.atan(0.1))
    assert follow_target(feet, np.array([1, 1, 0, 0, 0, 0], dtype=bool), G) == NEUTRAL
    steep = on_plane(0.0, 2.0, 0.0)
    assert follow_target(steep, ALL, G).pitch == pytest.approx(-FOLLOW_MAX_TILT)


def test_the_follow_pose_moves_at_the_posture_speeds_and_keeps_body_pose_on_top():
    f = GroundFollower(linear_speed=0.05, angular_speed=0.5)
    feet = on_plane(0.03, 0.1, 0.0)
    target = follow_target(feet, ALL, G)
    poses = [f.update(feet, ALL, G, 0.02) for _ in range(100)]
    steps = np.diff(np.array([NEUTRAL.as_tuple()] + [p.as_tuple() for p in poses]), axis=0)
    assert np.abs(steps[:, :3]).max() <= 0.05 * 0.02 + 1e-12
    assert np.linalg.norm(steps[:, 3:], axis=1).max() <= 0.5 * 0.02 + 1e-12
    assert poses[-1] == target
    op = BodyPose(z=0.01, roll=0.05)
    walk = f.posture(op)
    # body_pose is applied in the frame of the followed ground
    np.testing.assert_allclose(walk.rotation, target.rotation @ op.rotation, atol=1e-12)
    np.testing.assert_allclose(walk.translation, target.translation + target.rotation @ op.translation, atol=1e-12)
    # disabled: back to neutral at the same speeds
    for _ in range(200):
        f.update(feet, ALL, G, 0.02, enabled=False)
    assert f.pose == NEUTRAL and f.posture(op) is op


@pytest.mark.parametrize('gait', ['tripod', 'free'])
def test_controller_on_flat_ground_is_unchanged_by_following(gait):
    runs = []
    for follow in (True, False):
        c, t = standing_controller(gait, follow_ground=follow)
        c.set_body_pose(BodyPose(roll=0.05, z=0.005))
        out = []
        for _ in range(150):
            c.set_cmd_vel(0.08, 0.02, 0.1, t)
            out.append(c.tick(t))
            t += 0.02
        runs.append(out)
    assert any(o.modes.any() for o in runs[0])
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a.angles, b.angles)
        assert a.posture == b.posture


class SlopedFeet(PeriodicGait):
    """A tripod whose feet stand on a plane rising 5 % ahead (as a contact-sensing gait would
    have landed them on a slope), standing only, for the controller test below."""

    def __init__(self, feet, modes, params=None, model=None, **kw):
        super().__init__(PATTERNS['tripod'], feet, modes, params, **kw)

    @staticmethod
    def _slope(feet):
        feet[:, 2] += 0.05 * feet[:, 0]
        return feet

    def _output(self, s):
        out = super()._output(s)
        out.feet = self._slope(out.feet)
        return out

    @property
    def feet(self):
        return self._slope(super().feet)


def test_controller_tilts_the_body_to_the_plane_of_its_stance_feet(monkeypatch):
    monkeypatch.setitem(GAITS, 'sloped', SlopedFeet)
    outs = {}
    for follow in (True, False):
        c, t = standing_controller('sloped', follow_ground=follow)
        o = []
        for _ in range(60):
            o.append(c.tick(t))
            t += 0.02
        outs[follow] = o
    last = outs[True][-1]
    assert (last.modes == STANCE).all() and not last.held
    assert last.posture.pitch == pytest.approx(-math.atan(0.05), abs=1e-6)
    assert np.ptp(last.feet_body[:, 2]) < 1e-6                 # parallel to the feet's plane
    # the posture reached it at the posture speed (0.5 rad/s, 50 Hz), no jump
    pitches = [o.posture.pitch for o in outs[True]]
    assert max(abs(b - a) for a, b in zip(pitches, pitches[1:])) <= 0.5 / 50 + 1e-9
    off = outs[False][-1]
    assert off.posture == NEUTRAL and np.ptp(off.feet_body[:, 2]) > 0.015


def test_walk_runner_follow_ground_is_a_no_op_for_a_blind_gait():
    from tigerbug.experiment import run_walk
    from tigerbug.gait.base import BodyStep
    kw = dict(gait='free', command=BodyStep(0.005, 0.0, 0.0), cycles=120, physics='kinematic', hold_time=0.2)
    a, b = run_walk(**kw), run_walk(**kw, follow_ground=True)
    assert a.support_sequence == b.support_sequence and a.displacement == b.displacement
    np.testing.assert_array_equal(a.traces['angles'], b.traces['angles'])


def test_the_plane_is_that_of_the_stance_feet_that_touch_when_contacts_are_measured():
    from tigerbug.gait.base import Footing
    from tigerbug.posture import supporting
    modes = np.array([0, 1, 0, 0, 0, 0], dtype=np.uint8)
    down = modes == STANCE
    assert supporting(modes).tolist() == down.tolist()
    assert supporting(modes, Footing(down)).tolist() == down.tolist()            # blind: commanded
    contact = np.array([1, 0, 1, 1, 0, 1], dtype=bool)                           # leg 5 over a hole
    assert supporting(modes, Footing(down, contact)).tolist() == [True, False, True, True, False, True]
    # a stance foot that does not touch (over a dip, commanded 20 mm lower) does not tilt the body
    feet = home_feet(ground_z=G)
    feet[4, 2] -= 0.02
    assert follow_target(feet, supporting(modes, Footing(down, contact)), G) == NEUTRAL
    assert follow_target(feet, supporting(modes), G) != NEUTRAL


def test_height_only_follow_keeps_the_body_level():
    feet = on_plane(0.02, 0.1, 0.0)
    p = follow_target(feet, ALL, G, attitude=False)
    assert p == BodyPose(z=pytest.approx(0.02))
    f = GroundFollower(attitude=False)
    for _ in range(100):
        f.update(feet, ALL, G, 0.02)
    assert f.pose.roll == 0.0 and f.pose.pitch == 0.0 and f.pose.z == pytest.approx(0.02)
