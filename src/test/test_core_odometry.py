"""Leg odometry (tigerbug.odometry) fed by the core controller, against the kinematic virtual body
walked by the same joint angles: the dead reckoning follows the body, its covariance grows with
the distance walked and the angle turned, and it stays put while the robot stands."""
import math

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.odometry import LegOdometry, OdometryNoise, planar_motion
from tigerbug.sim import VirtualBody


def walk(gait, cmd, cycles, posture=None):
    c = Controller(ControllerConfig(gait=gait, stand_time=0.5))
    body, odo = VirtualBody(), LegOdometry(50.0)
    c.request_stand()
    if posture is not None:
        c.set_body_pose(posture)
    t, ests, truth = 0.0, [], []
    for i in range(cycles):
        if i > 40:
            c.set_cmd_vel(*cmd, t)
        out = c.tick(t)
        t += 0.02
        truth.append(body.step(out.angles.ravel(), 0.02))
        ests.append(odo.update_from(out))
    return ests, truth


def test_planar_motion_recovers_a_rigid_motion():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.3, 0.3, (4, 2))
    dx, dy, dyaw = 0.004, -0.002, 0.03
    r = np.array([[math.cos(dyaw), -math.sin(dyaw)], [math.sin(dyaw), math.cos(dyaw)]])
    after = (pts - [dx, dy]) @ r        # before = R after + t
    got = planar_motion(pts, after)
    assert got[:3] == pytest.approx((dx, dy, dyaw), abs=1e-12) and got[3] < 1e-12


@pytest.mark.parametrize('gait, cmd', [('tripod', (0.1, 0.0, 0.0)), ('tripod', (0.05, 0.03, 0.3)),
                                       ('wave', (0.0, 0.05, 0.0)), ('free', (0.08, 0.0, 0.1))])
def test_dead_reckoning_follows_the_body(gait, cmd):
    ests, truth = walk(gait, cmd, 600)
    e, s = ests[-1], truth[-1]
    dist = e.distance
    assert dist > 0.2
    err = math.hypot(e.x - s.position[0], e.y - s.position[1])
    sigma = math.sqrt(e.pose_covariance[0] + e.pose_covariance[7])
    # the kinematic body slips a little when support changes hands in a turn: within 1 sigma
    assert err < max(0.01 * dist, 1e-3) or err < sigma, (err, sigma, dist)
    assert e.yaw == pytest.approx(s.rpy[2], abs=max(0.01, 2 * math.sqrt(e.pose_covariance[35])))
    assert e.z == pytest.approx(s.position[2], abs=1e-3)
    assert e.unobserved_cycles == 0
    # the twist is the body's own, in base_link
    assert math.hypot(e.vx, e.vy) == pytest.approx(math.hypot(cmd[0], cmd[1]), rel=0.35, abs=0.01)


def test_covariance_grows_with_distance_and_turn_and_never_shrinks():
    ests, _ = walk('tripod', (0.1, 0.0, 0.2), 400)
    var_xy = np.array([e.pose_covariance[0] + e.pose_covariance[7] for e in ests])
    var_yaw = np.array([e.pose_covariance[35] for e in ests])
    assert np.all(np.diff(var_xy) >= -1e-15) and np.all(np.diff(var_yaw) >= -1e-15)
    e = ests[-1]
    nz = OdometryNoise()
    # at least the random walk of the distance and the turn (the heading adds more)
    assert var_xy[-1] >= 2 * nz.linear ** 2 * e.distance * 0.999
    assert var_yaw[-1] == pytest.approx(nz.angular ** 2 * e.turned + nz.heading_per_metre ** 2 * e.distance)
    cov = np.array(e.pose_covariance).reshape(6, 6)
    assert np.allclose(cov, cov.T) and np.all(np.linalg.eigvalsh(cov) > 0)


def test_standing_still_with_a_posture_does_not_move_the_estimate():
    tilt = BodyPose(0.01, 0.0, 0.0, 0.05, -0.04, 0.1)
    ests, truth = walk('tripod', (0.0, 0.0, 0.0), 200, posture=tilt)
    e, s = ests[-1], truth[-1]
    assert e.distance == 0.0 and e.pose_covariance[0] == 0.0
    # base_link = the neutral frame plus the posture: as the body the legs hold up
    assert (e.x, e.y, e.z) == pytest.approx(tuple(s.position), abs=1e-3)
    assert (e.roll, e.pitch, e.yaw) == pytest.approx(s.rpy, abs=1e-3)
