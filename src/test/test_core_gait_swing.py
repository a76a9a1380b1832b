"""The swing trajectory (thesis 4.5.3, Equation 14): the foot's height is a sine of the horizontal
distance covered, omega from the total swing distance."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.gait.swing import SwingTrajectory, ease, swing_height, swing_omega, swing_point

GROUND = -0.106
coord = st.floats(-0.3, 0.3)
heights = st.floats(0.005, 0.06)


def test_eq14_values():
    d, amp = 0.06, 0.03
    assert swing_omega(d) == pytest.approx(math.pi / d)
    assert swing_height(0.0, d, amp) == 0.0
    assert swing_height(d / 2, d, amp) == pytest.approx(amp)
    assert swing_height(d, d, amp) == pytest.approx(0.0, abs=1e-15)
    assert swing_height(d / 6, d, amp) == pytest.approx(amp * 0.5)
    # outside the swing the foot is on the ground
    assert swing_height(-0.01, d, amp) == 0.0 and swing_height(d + 0.01, d, amp) == pytest.approx(0.0, abs=1e-15)
    s = np.linspace(0, d, 7)
    np.testing.assert_allclose(swing_height(s, d, amp), amp * np.sin(math.pi * s / d))
    with pytest.raises(ValueError):
        swing_omega(0.0)


def test_ease_is_monotone_with_flat_ends():
    u = np.linspace(0, 1, 101)
    e = ease(u)
    assert e[0] == 0.0 and e[-1] == pytest.approx(1.0)
    assert np.all(np.diff(e) >= 0)
    assert e[1] - e[0] < 1e-3 and e[-1] - e[-2] < 1e-3        # zero slope at lift-off and touch-down


@settings(max_examples=200, deadline=None)
@given(x0=coord, y0=coord, x1=coord, y1=coord, amp=heights)
def test_swing_height_is_eq14_of_distance_covered(x0, y0, x1, y1, amp):
    start, target = np.array([x0, y0, GROUND]), np.array([x1, y1, GROUND])
    total = math.hypot(x1 - x0, y1 - y0)
    for u in np.linspace(0.0, 1.0, 11):
        p = swing_point(start, target, u, amp)
        s = math.hypot(p[0] - x0, p[1] - y0)                    # horizontal distance covered
        if total > 1e-6:
            assert p[2] - GROUND == pytest.approx(swing_height(s, total, amp), abs=1e-9)
            # the foot moves along the straight line from start to target
            cross = (x1 - x0) * (p[1] - y0) - (y1 - y0) * (p[0] - x0)
            assert abs(cross) < 1e-9
        assert GROUND - 1e-12 <= p[2] <= GROUND + amp + 1e-12
    np.testing.assert_allclose(swing_point(start, target, 0.0, amp), start, atol=1e-15)
    np.testing.assert_allclose(swing_point(start, target, 1.0, amp), target, atol=1e-15)
    # apex at half time: the foot is at foot_height
    assert swing_point(start, target, 0.5, amp)[2] == pytest.approx(GROUND + amp)


@settings(max_examples=100, deadline=None)
@given(x0=coord, y0=coord, x1=coord, y1=coord, amp=heights, h0=st.floats(0.0, 0.08))
def test_swing_from_mid_air_is_continuous_and_never_higher(x0, y0, x1, y1, amp, h0):
    """A gait switched mid-swing continues from the foot's height: no jump, no higher climb."""
    start, target = np.array([x0, y0, GROUND + h0]), np.array([x1, y1, GROUND])
    u = np.linspace(0.0, 1.0, 201)
    path = np.array([swing_point(start, target, ui, amp, GROUND) for ui in u])
    np.testing.assert_allclose(path[0], start, atol=1e-12)
    np.testing.assert_allclose(path[-1], target, atol=1e-12)
    assert np.all(path[:, 2] <= GROUND + max(amp, h0) + 1e-9)
    assert np.all(path[:, 2] >= GROUND - 1e-12)
    step = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert step.max() < 0.03 * (1 + math.hypot(x1 - x0, y1 - y0) / 0.1)   # no jump on a 200-step path


def test_vectorised_over_legs():
    starts = np.array([[0.2, 0.0, GROUND], [0.0, 0.2, GROUND + 0.01]])
    targets = starts + [[0.05, 0.0, 0.0], [0.0, -0.04, -0.01]]
    out = swing_point(starts, targets, np.array([0.5, 0.25]), np.array([0.03, 0.02]), GROUND)
    for k in range(2):
        np.testing.assert_allclose(out[k], swing_point(starts[k], targets[k], [0.5, 0.25][k],
                                                       [0.03, 0.02][k], GROUND))


def test_trajectory_by_distance_is_the_free_gait_view():
    tr = SwingTrajectory(np.array([0.2, 0.0, GROUND]), np.array([0.26, 0.0, GROUND]), 0.03)
    assert tr.distance == pytest.approx(0.06)
    for s in (0.0, 0.01, 0.03, 0.05, 0.06):
        p = tr.at_distance(s)
        assert p[0] - 0.2 == pytest.approx(s, abs=1e-9)
        assert p[2] - GROUND == pytest.approx(swing_height(s, 0.06, 0.03), abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 6), st.floats(-0.2, 1.2), st.floats(0.0, 0.06), st.floats(0.0, 0.03), st.integers(0, 2**32 - 1))
def test_a_few_legs_in_plain_floats_equal_the_vectorised_swing_bit_for_bit(n, u, amp, lifted, seed):
    """Up to six legs are computed row by row in plain floats, larger batches vectorised: the same
    operations in the same order, so the same positions exactly (starts on the ground and above)."""
    rng = np.random.default_rng(seed)
    starts = rng.uniform(-0.2, 0.2, (n, 3))
    starts[:, 2] = GROUND + lifted * rng.integers(0, 2, n)
    targets = rng.uniform(-0.2, 0.2, (n, 3))
    targets[:, 2] = GROUND
    progress = np.clip(u + rng.uniform(-0.1, 0.1, n), -0.2, 1.2)
    few = swing_point(starts, targets, progress, amp, GROUND)
    many = swing_point(np.tile(starts, (10, 1)), np.tile(targets, (10, 1)), np.tile(progress, 10), amp, GROUND)
    np.testing.assert_array_equal(few, many[:n])
    for k in range(n):
        np.testing.assert_array_equal(swing_point(starts[k], targets[k], progress[k], amp), few[k])
