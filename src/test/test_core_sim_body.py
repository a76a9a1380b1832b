"""The virtual body: rigid motion of the feet, slip, stability margin, tilted ground, falls."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.body import BodyPose, rotation_rpy, rpy_from_rotation
from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import STANDING_ANGLES, TIGERBUG
from tigerbug.sim import Ground, VirtualBody, stability_margin, support_polygon
from tigerbug.sim.body_motion import rigid_fit

DT = 0.02
HOME = foot_positions(STANDING_ANGLES)


def angles_for(feet_body):
    ik = inverse_kinematics(feet_body)
    assert ik.reachable.all()
    return ik.angles


def standing(ground=None):
    body = VirtualBody(ground=ground)
    body.step(STANDING_ANGLES, DT)
    return body


def test_lies_on_the_ground_until_the_legs_are_powered():
    body = VirtualBody()
    s = body.step(np.full(18, np.nan), DT)
    assert s.lying and not s.contacts.any() and not s.powered.any()
    assert s.position[2] == pytest.approx(body.belly_height)
    s = body.step(np.zeros(18), DT)
    assert s.contacts.all() and not s.belly_contact and s.powered.all()
    assert s.position[2] == pytest.approx(TIGERBUG.tibia)      # foot 0.106 m below the hip
    assert not s.fell and s.falls == 0


def test_a_limp_leg_carries_nothing():
    body = standing()
    q = np.zeros((6, 3))
    q[2] = np.nan
    s = body.step(q, DT)
    assert not s.contacts[2] and s.contacts[[0, 1, 3, 4, 5]].all() and not s.fell


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.02, 0.02), st.floats(-0.02, 0.02), st.floats(-0.015, 0.015),
       st.floats(-0.08, 0.08), st.floats(-0.08, 0.08), st.floats(-0.3, 0.3),
       st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_a_rigid_motion_of_the_feet_gives_exactly_that_body_motion(x, y, z, roll, pitch, yaw,
                                                                      slope_roll, slope_pitch):
    ground = Ground(slope_roll, slope_pitch)
    body = standing(ground)
    r0, t0 = body.state.rotation, body.state.position
    pose = BodyPose(x, y, z, roll, pitch, yaw)
    s = body.step(angles_for(pose.feet_in_body(HOME)), DT)
    # feet fixed in the neutral frame: the body is now at ``pose`` in that frame
    assert s.contacts.all() and not s.slip.any()
    np.testing.assert_allclose(s.rotation, r0 @ pose.rotation, atol=1e-9)
    np.testing.assert_allclose(s.position, t0 + r0 @ pose.translation, atol=1e-9)


def test_rigid_fit_recovers_a_transform():
    rng = np.random.default_rng(3)
    src = rng.normal(size=(6, 3))
    r = rotation_rpy(0.3, -0.2, 1.1)
    t = np.array([0.1, -0.2, 0.3])
    r2, t2 = rigid_fit(src, src @ r.T + t)
    np.testing.assert_allclose(r2, r, atol=1e-12)
    np.testing.assert_allclose(t2, t, atol=1e-12)


def test_slip_when_the_contacts_cannot_stay_put():
    body = standing()
    feet = HOME.copy()
    feet[0, 1] += 0.006                 # leg 1 drags sideways, the others stay: not rigid
    s = body.step(angles_for(feet), DT)
    assert s.contacts.all()
    assert s.slip[0] > 0.004            # leg 1 slides most of the way ...
    assert s.slip[1:].max() > 0.0       # ... and drags the body (and the others) along
    assert -0.006 / 6 - 1e-6 < s.position[1] < 0.0   # the foot pushes the body the other way
    # a rigid motion of all six: no slip
    s = body.step(angles_for(BodyPose(x=0.004).feet_in_body(feet)), DT)
    assert not s.slip.any()
    assert body.slip_total[0] == pytest.approx(s.slip_total[0]) and s.slip_total[0] > 0.004


def test_stability_margin_sign():
    square = support_polygon(np.array([[1.0, 1.0], [-1, 1], [-1, -1], [1, -1], [0.2, 0.1]]))
    assert len(square) == 4
    assert stability_margin(square, (0.0, 0.0)) == pytest.approx(1.0)
    assert stability_margin(square, (0.5, 0.0)) == pytest.approx(0.5)
    assert stability_margin(square, (1.0, 0.3)) == pytest.approx(0.0)
    assert stability_margin(square, (1.5, 0.0)) == pytest.approx(-0.5)
    assert stability_margin(square, (2.0, 2.0)) == pytest.approx(-math.sqrt(2))
    assert stability_margin(square[:2], (0.0, 0.0)) < 0


def lifted(legs, dz=0.03):
    feet = HOME.copy()
    for k in legs:
        feet[k - 1, 2] += dz
    return angles_for(feet)


def test_tripod_lifted_is_stable():
    body = standing()
    s = body.step(lifted([2, 4, 6]), DT)
    assert s.contacts.tolist() == [True, False, True, False, True, False]
    # centre of mass over the triangle of feet 1, 3, 5: inradius of the equilateral triangle
    assert s.margin == pytest.approx(0.239 / 2, abs=1e-6)
    assert not s.fell and s.falls == 0
    assert s.position[2] == pytest.approx(0.106)


def test_a_fall_is_reported_and_the_body_tips():
    body = standing()
    s = body.step(lifted([1, 2, 3, 6]), DT)    # legs 4 and 5 alone: the COM is off their edge
    assert s.margin < 0
    assert s.fell and s.falls == 1
    roll, pitch, _ = s.rpy
    assert math.hypot(roll, pitch) > 0.05      # it tipped over
    s = body.step(lifted([1, 2, 3, 6]), DT)    # lying tipped: still not stable, one fall event
    assert s.falls == 1
    s = body.step(STANDING_ANGLES, DT)        # all legs down again: it stands up
    assert s.contacts.all() and not s.fell and s.falls == 1
    assert math.hypot(*s.attitude) < 1e-6


@pytest.mark.parametrize('slope_roll, slope_pitch', [(0.0, math.radians(10)), (0.1, -0.2), (-0.26, 0.0)])
def test_attitude_on_a_tilted_plane(slope_roll, slope_pitch):
    ground = Ground(slope_roll, slope_pitch)
    body = standing(ground)
    s = body.state
    assert s.attitude == pytest.approx((slope_roll, slope_pitch), abs=1e-9)
    assert np.allclose(ground.height(s.feet), 0.0, atol=1e-9)
    # a body posture that cancels the gradient levels the body
    roll, pitch, yaw = rpy_from_rotation(ground.rotation.T)
    s = body.step(angles_for(BodyPose(roll=roll, pitch=pitch, yaw=yaw).feet_in_body(HOME)), DT)
    assert math.hypot(*s.attitude) < 1e-9 and s.contacts.all()


def test_centre_of_mass_projects_along_gravity_on_a_slope():
    """On a slope the centre of mass, 0.106 m above the ground, projects vertically onto the
    plane downhill of the body centre: the margin shrinks by ~h tan(slope) on the downhill side."""
    slope = math.radians(20)
    body = standing(Ground(0.0, slope))
    flat = standing()
    # legs at 0 and 180 deg lie on the pitch axis' perpendicular: the downhill edge is the
    # hexagon edge between legs 1 and 2 / 1 and 6 (x > 0 goes down for a positive pitch)
    shift = 0.106 * math.tan(slope)
    assert body.state.margin == pytest.approx(flat.state.margin - shift * math.cos(math.radians(30)),
                                              abs=2e-3)


def test_fields_computed_when_read_are_those_of_their_own_step():
    """The kinematic state's forces, angular velocity and specific force are computed when first
    read (``KinematicState``): read long after their step (the body has walked on, a copy was
    taken, a leg went limp) they equal what was computed at once, step by step, from that step's
    pose, contacts and time step."""
    import copy
    import pickle

    from tigerbug.sim.body_motion import _WEIGHT_PER_KG, rotation_vector
    from tigerbug.sim.contact import static_normal_forces

    body = VirtualBody(ground=Ground(0.0, math.radians(8)))
    home = foot_positions(STANDING_ANGLES)
    states, eager = [], []
    prev_r = body.state.rotation
    for i in range(40):
        feet = home.copy()
        feet[::2, 2] += 0.02 * math.sin(math.pi * (i % 10) / 10)       # a tripod lifts and lands
        feet[:, 0] += 0.002 * i
        q = inverse_kinematics(feet).angles
        if i == 25:
            q[1] = np.nan                                               # a limp leg
        s = body.step(q, 0.02)
        g = body.ground
        contact = body._contact                     # the feet, then the belly points
        com_xy = g.to_plane(g.project_along_gravity(s.rotation @ body.com + s.position))
        share = static_normal_forces(g.to_plane(body._anchors[contact]), com_xy, body.mass * _WEIGHT_PER_KG)
        every = np.zeros(12)
        every[contact] = share
        eager.append((every[:6], rotation_vector(prev_r.T @ s.rotation) / 0.02, s.rotation.T @ np.array([0, 0, 9.80665])))
        prev_r = s.rotation
        states.append(s if i % 3 else copy.deepcopy(s) if i % 2 else pickle.loads(pickle.dumps(s)))
    for s, (f, w, a) in zip(states, eager):
        assert np.array_equal(s.forces, f)
        assert np.array_equal(s.angular_velocity, w)
        assert np.array_equal(s.specific_force, a)
        if s.contacts.any() and not s.belly_contact:            # the feet carry the weight
            assert s.forces.sum() == pytest.approx(body.mass * _WEIGHT_PER_KG)
