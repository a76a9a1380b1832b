"""Kinematics of TigerBug's legs: Eq. A2 / Table 2, closed-form and differential IK, body pose."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tigerbug.body import BodyPose, quaternion_from_rpy, rotation_rpy, rpy_from_quaternion
from tigerbug.drift import repeat_closed_form, repeat_differential
from tigerbug.kinematics import (KinematicsError, differential_ik, differential_ik_step, foot_positions,
                                 inverse_kinematics, jacobian, leg_transform, unclamped)
from tigerbug.model import (JOINT_NAMES, STANDING_ANGLES, TIGERBUG, anterior, joint_name, posterior)
from tigerbug.workspace import home_feet

M = TIGERBUG
LO, HI = M.lower_limits, M.upper_limits


def eq_a2(leg, q):
    """Appendix A, Equation A2, written out literally from the thesis (DH variables)."""
    th1, th2, th3 = q[0] + M.zero_offsets[0], q[1] + M.zero_offsets[1], q[2] + M.zero_offsets[2]
    i = (leg - 1) * math.pi / 3
    ci, si, c1, s1, c2, s2 = math.cos(i), math.sin(i), math.cos(th1), math.sin(th1), math.cos(th2), math.sin(th2)
    c23, s23 = math.cos(th2 - th3), math.sin(th2 - th3)
    D, l1, l2, l3 = M.body_radius, M.coxa, M.femur, M.tibia
    return np.array([D * ci + l1 * (c1 * ci - s1 * si) + c2 * l2 * (c1 * ci - s1 * si) + l3 * (c1 * ci - s1 * si) * c23,
                     D * si + l1 * (c1 * si + s1 * ci) + c2 * l2 * (c1 * si + s1 * ci) + l3 * (c1 * si + s1 * ci) * c23,
                     l2 * s2 + l3 * s23])


joint_boxes = arrays(np.float64, (6, 3), elements=st.floats(0, 1)).map(lambda u: LO + u * (HI - LO))


def test_model_data_from_the_thesis():
    assert (M.body_radius, M.coxa, M.femur, M.tibia) == (0.096, 0.042, 0.101, 0.106)        # Table C1
    assert [(lim.lower, lim.upper) for lim in M.joint_limits] == [(-1.05, 1.05), (-0.785, 0.785), (-0.785, 0.785)]
    assert M.servos[1][2].channel == 10 and M.servos[5][0].centre_us == 1570               # Tables B1, B2
    channels = [s.channel for k in range(1, 7) for s in M.servos[k]]
    assert len(set(channels)) == 18
    assert M.pwm_per_rad == 286.48                                                          # Eq. B1
    assert JOINT_NAMES[:3] == ('leg1_hip', 'leg1_knee', 'leg1_ankle') and len(JOINT_NAMES) == 18
    assert joint_name(6, 'ankle') == 'leg6_ankle'
    assert [anterior(k) for k in range(1, 7)] == [2, 3, 4, 5, 6, 1]
    assert [posterior(k) for k in range(1, 7)] == [6, 1, 2, 3, 4, 5]


def test_servo_centre_is_the_standing_pose():
    feet = foot_positions(STANDING_ANGLES)
    assert np.allclose(np.hypot(feet[:, 0], feet[:, 1]), 0.239)
    assert np.allclose(feet[:, 2], -0.106)
    angles = np.arctan2(feet[:, 1], feet[:, 0])
    assert np.allclose(np.unwrap(angles), np.arange(6) * math.pi / 3)


@settings(max_examples=200, deadline=None)
@given(joint_boxes)
def test_fk_equals_equation_a2_and_the_dh_product(q):
    feet = foot_positions(q)
    for k in range(6):
        assert np.allclose(feet[k], eq_a2(k + 1, q[k]), atol=1e-12)
        assert np.allclose(feet[k], leg_transform(k + 1, q[k])[:3, 3], atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(joint_boxes)
def test_ik_inverts_fk_across_the_joint_limit_box(q):
    result = inverse_kinematics(foot_positions(q))
    assert result.reachable.all()
    assert np.allclose(result.angles, q, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(joint_boxes, st.integers(1, 6))
def test_jacobian_matches_finite_differences(q, leg):
    j = jacobian(leg, q[leg - 1])
    h = 1e-7
    num = np.empty((3, 3))
    for i in range(3):
        dq = np.zeros((6, 3))
        dq[leg - 1, i] = h
        num[:, i] = (foot_positions(q + dq)[leg - 1] - foot_positions(q - dq)[leg - 1]) / (2 * h)
    assert np.allclose(j, num, atol=1e-7)


@settings(max_examples=100, deadline=None)
@given(arrays(np.float64, (6, 3), elements=st.floats(-0.6, 0.6)))
def test_unreachable_targets_give_the_nearest_pose_inside_the_limits(offsets):
    targets = foot_positions(STANDING_ANGLES) + offsets
    result = inverse_kinematics(targets)
    assert np.all(np.isfinite(result.angles))
    assert M.within_limits(result.angles).all()
    reached = foot_positions(result.angles)
    assert np.allclose(np.linalg.norm(reached - targets, axis=1), result.error)
    assert np.all(result.reachable == (result.error <= 1e-6))


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, (6, 3), elements=st.floats(-0.3, 0.3)))
def test_one_stance_ik_equals_the_batched_ik_bit_for_bit(offsets):
    """A single stance (6, 3) is solved in plain floats, batches (..., 6, 3) vectorised: the same
    operations in the same order, so the same angles, errors and reachability exactly."""
    targets = foot_positions(STANDING_ANGLES) + offsets
    one, batch = inverse_kinematics(targets), inverse_kinematics(targets[None])
    np.testing.assert_array_equal(one.angles, batch.angles[0])
    np.testing.assert_array_equal(one.error, batch.error[0])
    np.testing.assert_array_equal(one.reachable, batch.reachable[0])


@settings(max_examples=500, deadline=None)
@given(arrays(np.float64, (6, 3), elements=st.floats(-0.15, 0.15)), st.lists(st.integers(0, 5), min_size=1, max_size=6),
       st.sampled_from([1.0, 1e-3, 1e-9]))
def test_unclamped_legs_are_reachable_whatever_the_others(offsets, legs, spread):
    """``unclamped`` (the closed form of some legs alone, clamping nothing) answers True only where
    ``inverse_kinematics`` of the whole stance reports every one of those legs reachable -- the
    others clamped or not -- and False wherever one of them clamps (a leg a clamp kept reachable
    included: that one the caller asks the whole IK about)."""
    targets = foot_positions(STANDING_ANGLES) + offsets * spread
    if spread == 1e-9:                      # at a joint limit: the clamps' edges
        targets = foot_positions(np.clip(STANDING_ANGLES + offsets * 20.0, LO, HI)) + offsets * 1e-9
    ik = inverse_kinematics(targets)
    legs = sorted(set(legs))
    got = unclamped(targets.tolist(), legs)
    if got:
        assert all(ik.reachable[k] for k in legs)
    alone = [unclamped(targets.tolist(), [k]) for k in legs]
    assert got == all(alone)
    # a leg unclamped is reachable; one clamped is what the whole IK's clamp reports (the same
    # angles as the exact solution only where nothing clamped)
    for k, ok in zip(legs, alone):
        assert not ok or ik.reachable[k]
    if not any(unclamped(targets.tolist(), [k]) is False for k in range(6)):
        assert ik.reachable.all()


def test_unclamped_refuses_targets_it_cannot_solve():
    feet = foot_positions(STANDING_ANGLES).tolist()
    assert unclamped(feet, list(range(6)))
    for bad in (math.nan, math.inf, 1e300):
        rows = [list(r) for r in feet]
        rows[2][0] = bad
        assert not unclamped(rows, [2]) and unclamped(rows, [0, 1, 3])


def test_strict_ik_names_the_unreachable_leg_and_nan_is_refused():
    targets = foot_positions(STANDING_ANGLES)
    targets[3, 0] -= 0.5
    with pytest.raises(KinematicsError, match='leg 4'):
        inverse_kinematics(targets, strict=True)
    with pytest.raises(KinematicsError, match='leg 4'):
        inverse_kinematics(targets[None], strict=True)
    targets[3] = np.nan
    with pytest.raises(KinematicsError, match='not finite'):
        inverse_kinematics(targets)
    with pytest.raises(KinematicsError, match='not finite'):
        inverse_kinematics(targets[None])


def test_differential_step_is_eq_8_and_stays_inside_the_limits():
    q = np.array([0.2, -0.1, 0.3])
    dp = np.array([0.001, -0.0005, 0.0007])
    q1 = differential_ik_step(3, q, dp)
    assert np.allclose(q1 - q, np.linalg.solve(jacobian(3, q), dp))
    # A huge step ends clamped at the limits, never NaN or outside (3.3: "wildly inaccurate").
    q2 = differential_ik_step(3, q, np.array([0.5, 0.5, -0.5]))
    assert np.all(np.isfinite(q2)) and M.within_limits(q2)
    all_q = differential_ik(np.zeros((6, 3)), np.full((6, 3), 0.001))
    assert all_q.shape == (6, 3)


def test_differential_step_refuses_a_singular_jacobian():
    stretched = np.array([0.0, 0.0, -math.pi / 2])       # theta3 = 0: leg straight, J rank 2
    with pytest.raises(KinematicsError, match='singular'):
        differential_ik_step(1, stretched, np.array([0.001, 0, 0]))


def test_differential_ik_drifts_over_repeated_motion_and_rehoming_or_closed_form_removes_it():
    drift = repeat_differential(100)
    assert drift[0] > 1e-4                      # ~2 mm after one 24-move cycle of 5 mm moves
    assert drift[9] > 5 * drift[0] and drift[-1] > 0.02          # it accumulates (3.3)
    rehomed = repeat_differential(100, home_every=1)
    assert rehomed.max() < 1e-12
    assert repeat_closed_form(100).max() < 1e-9


def test_body_pose_keeps_the_feet_on_the_ground():
    feet = foot_positions(STANDING_ANGLES)
    pose = BodyPose(0.01, -0.02, 0.015, 0.1, -0.05, 0.2)
    in_body = pose.feet_in_body(feet)
    assert np.allclose(pose.feet_in_neutral(in_body), feet)
    # the rigid transform preserves every distance between feet
    d0 = np.linalg.norm(feet[:, None] - feet[None], axis=2)
    d1 = np.linalg.norm(in_body[:, None] - in_body[None], axis=2)
    assert np.allclose(d0, d1)
    # raising the body lowers the feet in the body frame by the same amount
    assert np.allclose(BodyPose(z=0.02).feet_in_body(feet)[:, 2], feet[:, 2] - 0.02)
    result = inverse_kinematics(in_body)
    assert result.reachable.all()


def test_body_differential_moves_compound_in_the_body_frame():
    # 5.2.1 / Figure 18: rotate about -z, then translate along (the rotated) y, then rotate about +x
    pose = BodyPose().compose(BodyPose(yaw=-0.2)).compose(BodyPose(y=0.02)).compose(BodyPose(roll=0.1))
    assert np.isclose(pose.yaw, -0.2) and np.isclose(pose.roll, 0.1)
    assert np.allclose(pose.translation, [0.02 * math.sin(0.2), 0.02 * math.cos(0.2), 0.0])
    r = pose.rotation
    assert np.allclose(r, rotation_rpy(0, 0, -0.2) @ rotation_rpy(0.1, 0, 0))


@settings(max_examples=100, deadline=None)
@given(st.floats(-1.5, 1.5), st.floats(-1.4, 1.4), st.floats(-3.1, 3.1))
def test_quaternion_round_trip(roll, pitch, yaw):
    assert np.allclose(rpy_from_quaternion(*quaternion_from_rpy(roll, pitch, yaw)), (roll, pitch, yaw), atol=1e-9)


@settings(max_examples=2000, deadline=None)
@given(st.floats(), st.floats(), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0))
def test_abs_of_a_complex_number_is_np_hypot_bit_for_bit(x, y, u, v):
    """The plain-float cycle (the one-stance IK, the periodic gait, the step cap, the Eq. 13 totals)
    takes horizontal distances as abs(complex(x, y)): the same C hypot as np.hypot (math.hypot is
    not: it rounds differently now and then). Where the length overflows, abs raises
    OverflowError (np.hypot: inf), and the callers fall back to numpy."""
    for a, b in ((x, y), (u, v), (u * 1e-3, v)):
        with np.errstate(over='ignore'):
            expected = float(np.hypot(a, b))
        try:
            got = abs(complex(a, b))
        except OverflowError:
            assert expected == math.inf and math.isfinite(a) and math.isfinite(b)
            continue
        assert got.hex() == expected.hex()
    rng = np.random.default_rng(abs(int(u * 1e6)))
    xs, ys = rng.normal(0.0, 0.1, 64), rng.normal(0.0, 0.1, 64)
    assert [abs(complex(a, b)) for a, b in zip(xs.tolist(), ys.tolist())] == np.hypot(xs, ys).tolist()


@settings(max_examples=2000, deadline=None)
@given(st.floats(0.0, math.pi), st.floats(allow_nan=True, allow_infinity=False), st.integers(0, 2**32 - 1))
def test_math_sin_is_np_sin_bit_for_bit(phase, x, seed):
    """The free gait's swing heights (Eq. 14) take math.sin leg by leg for np.sin of the six
    phases: numpy's float64 sine is the C library's on this build (an AVX-512 build of numpy has
    a sine of its own: there this fails, and the gait must go back to np.sin). The phases lie in
    [0, pi]; any finite float and NaN too. An infinite one math.sin refuses (the gait: numpy)."""
    for v in (phase, x, -phase, phase * 1e-9):
        assert math.sin(v).hex() == float(np.sin(v)).hex()
    rows = np.random.default_rng(seed).uniform(0.0, math.pi, (16, 6))
    for row in rows.tolist():
        assert [math.sin(v) for v in row] == np.sin(row).tolist()
    with pytest.raises(ValueError):
        math.sin(math.inf)


@pytest.mark.parametrize('scale', [1e154, 1e200, 1e307])
def test_one_stance_ik_of_targets_beyond_the_largest_distance_is_the_batched_ik(scale):
    """A target so far out that its horizontal distance overflows (np.hypot: inf, abs(complex)
    raises) gives the batched IK's angles, reachable flags and errors."""
    feet = home_feet() * scale
    with np.errstate(all='ignore'):
        one = inverse_kinematics(feet)
        batch = inverse_kinematics(feet[None])
    assert one.angles.tobytes() == batch.angles[0].tobytes()
    assert one.reachable.tolist() == batch.reachable[0].tolist() == [False] * 6
    assert one.error.tobytes() == batch.error[0].tobytes()
