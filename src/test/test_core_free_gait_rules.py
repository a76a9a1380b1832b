"""The rules of the restrictedness free gait (thesis 4.4.3, 4.5.1-4.5.4, 5.3.1, Eq. 14), one by one,
and the invariant behind them all: two neighbours are never in swing together."""
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tigerbug.gait import make_gait
from tigerbug.gait.base import STANCE, SWING, BodyStep, GaitParams
from tigerbug.gait.free import FreeGait
from tigerbug.gait.free_rules import FreeRules
from tigerbug.gait.periodic import PATTERNS, PeriodicGait
from tigerbug.gait.swing import swing_height
from tigerbug.kinematics import inverse_kinematics
from tigerbug.workspace import home_feet

HOME = home_feet()
GROUND = HOME[0, 2]
FWD = BodyStep(0.005, 0.0, 0.0)
#: the restrictedness rules alone: a walk from standing not begun in step and no lift as a
#: neighbour lands (those two rules: test_core_free_gait_switches)
R_ONLY = FreeRules(start_in_step=False, follow_landing=False)


def rules(**kw) -> FreeRules:
    return replace(R_ONLY, **kw)


def start(swing_legs=(), params=None, **kw):
    """A free gait standing at home; ``swing_legs`` (1-based) in the middle of their swing."""
    p = params or GaitParams(step_length=0.005)
    modes = np.zeros(6, dtype=np.uint8)
    feet = HOME.copy()
    for k in swing_legs:
        modes[k - 1] = SWING
        feet[k - 1, 2] += p.foot_height
    prog = [0.5 if m else 0.0 for m in modes]
    kw.setdefault('rules', R_ONLY)
    return FreeGait(feet, modes, p, swing_progress=prog, **kw)


def adjacent_swings(modes):
    sw = np.asarray(modes).astype(bool)
    return int(np.count_nonzero(sw & np.roll(sw, -1)))


def test_registered_and_built_from_any_gait():
    g = make_gait('free', HOME, np.zeros(6, dtype=np.uint8), GaitParams(), ground_z=GROUND)
    assert isinstance(g, FreeGait) and g.name == 'free' and g.ground_z == GROUND
    np.testing.assert_allclose(g.restrictedness_values, 0.4)
    with pytest.raises(ValueError):
        FreeGait(HOME, [0, 0, 0, 0, 0, 2])
    with pytest.raises(ValueError):
        FreeGait(HOME * np.nan, np.zeros(6))
    with pytest.raises(ValueError):
        FreeGait(HOME, np.zeros(6), hold='nowhere')


def test_standing_still_lifts_nothing():
    g = start()
    for _ in range(50):
        out = g.step(BodyStep())
    assert not out.modes.any() and g.cycle == 50
    np.testing.assert_allclose(out.feet, HOME)
    assert g.pattern_name == '' and not g.walking


def test_stance_feet_move_with_the_ground():
    g = start()
    out = g.step(BodyStep(0.004, -0.002, 0.01))
    np.testing.assert_allclose(out.feet, BodyStep(0.004, -0.002, 0.01).ground_motion(HOME))
    assert g.body_moved == BodyStep(0.004, -0.002, 0.01)


def test_a_leg_lifts_only_near_the_maximum_and_while_rising():
    """4.4.3 and 4.5.1: a stance leg swings when its R is near the maximum and rising; a leg as
    restricted whose R falls (the body walks it back towards home) stays in stance."""
    p = GaitParams(step_length=0.005, max_restrictedness=0.7)
    behind = HOME.copy()
    behind[3, 0] -= 0.045                          # leg 4, 45 mm behind: R about 0.85
    ahead = HOME.copy()
    ahead[3, 0] += 0.045                           # the same leg 45 mm ahead
    for feet, walk, lifts in ((behind, FWD, True), (ahead, FWD, False)):
        g = FreeGait(feet, np.zeros(6, dtype=np.uint8), p, rules=rules(near_band=0.15))
        r0 = g.restrictedness_values[3]
        assert r0 >= p.max_restrictedness - 0.15
        g.step(walk)                               # first move: sets the trend
        out = g.step(walk)
        assert bool(out.modes[3]) == lifts, (lifts, out.modes, out.restrictedness)
    # far from the maximum nothing lifts although R rises
    g = start(params=p)
    out = g.step(FWD)
    out = g.step(FWD)
    assert out.restrictedness.max() < 0.55 and not out.modes.any()


def test_over_the_maximum_a_stance_leg_does_not_move():
    """4.5.2: a stance leg over the maximum stays where it is until it can swing (its foot is
    dragged, hold='leg'), and swings as soon as both neighbours are down."""
    p = GaitParams(step_length=0.005, max_restrictedness=0.6)
    feet = HOME.copy()
    feet[0, 0] -= 0.07                             # leg 1 far back: R 0.82
    modes = np.array([0, 1, 0, 0, 0, 1], dtype=np.uint8)   # its neighbours in the air
    feet[[1, 5], 2] += p.foot_height
    g = FreeGait(feet, modes, p, swing_progress=[0, 0.5, 0, 0, 0, 0.5], rules=R_ONLY)
    assert g.restrictedness_values[0] > p.max_restrictedness
    held = feet[0].copy()
    lifted_at = None
    for i in range(12):
        out = g.step(FWD)
        if out.modes[0] == SWING:
            lifted_at = i
            break
        np.testing.assert_allclose(out.feet[0], held)          # not moved
        assert g.blocked[0] and g.dragged[0]
        assert out.feet[2, 0] < feet[2, 0]                      # the others carried the body
    # the neighbours' half swings take 6 cycles at 5 mm; leg 1 lifts the cycle after they land
    assert lifted_at == 6


def test_hold_body_waits_instead_of_dragging():
    p = GaitParams(step_length=0.005, max_restrictedness=0.6)
    feet = HOME.copy()
    feet[0, 0] -= 0.07
    modes = np.array([0, 1, 0, 0, 0, 1], dtype=np.uint8)
    feet[[1, 5], 2] += p.foot_height
    g = FreeGait(feet, modes, p, swing_progress=[0, 0.5, 0, 0, 0, 0.5], hold='body', rules=R_ONLY)
    out = g.step(FWD)
    np.testing.assert_allclose(out.feet[[0, 2, 3, 4]], feet[[0, 2, 3, 4]])   # no stance foot moved
    assert g.body_moved.is_zero() and not g.dragged.any()
    assert out.modes[1] == SWING and out.feet[1, 0] > feet[1, 0]             # the swings go on


def test_a_leg_that_lands_restricted_moves_once():
    """4.5.2 / 5.3.1: right after landing a leg may move although over the maximum; it keeps
    moving while that lowers its R."""
    p = GaitParams(step_length=0.005, max_restrictedness=0.45)
    g = start((4,), params=p)                      # leg 4 lands 30 mm ahead of home: R > 0.45
    for _ in range(6):
        out = g.step(FWD)
    assert out.modes[3] == STANCE and out.restrictedness[3] > p.max_restrictedness
    landed = out.feet[3].copy()
    out = g.step(FWD)
    assert out.feet[3, 0] == pytest.approx(landed[0] - 0.005)                # moved once
    r = [out.restrictedness[3]]
    for _ in range(3):
        before = g.feet[3].copy()
        out = g.step(FWD)
        if out.modes[3] == STANCE and r[-1] > p.max_restrictedness:
            assert out.feet[3, 0] == pytest.approx(before[0] - 0.005)        # R falls: may go on
        r.append(out.restrictedness[3])
    assert r[1] < r[0]


def test_swing_follows_equation_14_and_lands_swing_distance_ahead():
    p = GaitParams(step_length=0.005, swing_distance=0.06, foot_height=0.03)
    g = start(params=p)
    out = g.step(FWD)
    while not out.modes.any():
        before = g.feet
        out = g.step(FWD)
    k = int(np.flatnonzero(out.modes)[0])
    lift = g.lift_points[k]
    np.testing.assert_allclose(lift, before[k])          # the swing began where the foot was
    heights, covered = [], []
    while True:                                          # the cycle that lifts covers 5 mm too
        heights.append(out.feet[k, 2] - GROUND)
        covered.append(float(np.hypot(*(out.feet[k, :2] - lift[:2]))))
        if out.modes[k] == STANCE:
            break
        out = g.step(FWD)
    # 12 cycles of 5 mm; Eq. 14 of the distance covered, the last one on the ground
    assert len(heights) == 12
    np.testing.assert_allclose(covered, np.arange(1, 13) * 0.005, atol=1e-9)
    np.testing.assert_allclose(heights, swing_height(np.array(covered), 0.06, 0.03), atol=1e-12)
    assert heights[-1] == 0.0 and max(heights) == pytest.approx(0.03)
    assert out.feet[k, 0] == pytest.approx(lift[0] + 0.06)


def test_least_recently_used_leg_is_checked_first():
    """4.5.4: of two neighbours equally ready, the one that swung longer ago goes; a leg that
    switches goes to the back of the FIFO."""
    for order, first in (([0, 1, 2, 3, 4, 5], 0), ([1, 0, 2, 3, 4, 5], 1)):
        g = start(lru_order=order, rules=rules(yield_to_restricted=False, stagger=False))
        while not g.modes.any():
            g.step(BodyStep(0.0, 0.0, 0.02))       # turning in place: all six legs alike
        swung = np.flatnonzero(g.modes).tolist()
        assert first in swung and (1 - first) not in swung
        assert swung == [first, first + 2, first + 4]
        assert g.lru == [k for k in order if k not in swung] + [k for k in order if k in swung]


def test_a_more_restricted_neighbour_goes_first():
    """4.4.3: a leg does not take the swing from a neighbour that needs it more."""
    p = GaitParams(step_length=0.005, max_restrictedness=0.7)
    feet = HOME.copy()
    feet[3, 0] -= 0.04                     # leg 4 behind: R 0.72
    feet[4, 0] -= 0.04                     # leg 5 (checked later) behind as well
    g = FreeGait(feet, np.zeros(6, dtype=np.uint8), p, rules=rules(stagger=False))
    r = g.restrictedness_values
    g.step(FWD)
    out = g.step(FWD)
    assert out.modes[3] != out.modes[4]
    more = 3 if r[3] > r[4] else 4
    assert out.modes[more] == SWING


def test_neighbours_in_the_air_at_the_start_land_before_the_body_moves():
    """A start with neighbours in swing (4 and 5 here, or all six): the body waits, no leg lifts
    next to a leg in the air, and the swings finish (half a swing: 6 cycles at 5 mm)."""
    for legs in ((4, 5), (1, 2, 3, 4, 5, 6), (2, 3, 5)):
        g = start(legs)
        for _i in range(6):
            before = g.feet
            out = g.step(FWD)
            assert g.body_moved.is_zero()
            stance = out.modes == STANCE
            assert np.all(out.feet[stance & (before[:, 2] <= GROUND + 1e-12)] ==
                          before[stance & (before[:, 2] <= GROUND + 1e-12)])
        assert not out.modes.any()
        out = g.step(FWD)
        assert g.body_moved == FWD


def test_taking_over_a_swing_from_a_fixed_gait():
    p = GaitParams(step_length=0.005)
    fixed = PeriodicGait(PATTERNS['tripod'], HOME, np.zeros(6, dtype=np.uint8), p)
    for _ in range(7):
        out = fixed.step(FWD)
    assert out.modes.any() and np.any(out.feet[:, 2] > GROUND + 0.005)
    g = make_gait('free', fixed.feet, fixed.modes, p, ground_z=fixed.ground_z)
    np.testing.assert_allclose(g.feet, fixed.feet)                       # no reset
    first = g.step(FWD)
    assert np.abs(first.feet - out.feet).max() < 0.02                    # continues from there
    for _ in range(40):
        first = g.step(FWD)
        assert adjacent_swings(first.modes) == 0


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(start_modes=st.lists(st.integers(0, 1), min_size=6, max_size=6),
       commands=st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
                         min_size=1, max_size=4),
       max_r=st.sampled_from([0.6, 0.75, 0.9, 0.95]),
       hold=st.sampled_from(['leg', 'body']),
       rules_=st.sampled_from(['restrictedness alone', 'default']))
def test_never_two_neighbours_swing_together(start_modes, commands, max_r, hold, rules_):
    """Whatever the start, commands (changing direction at any time), parameters and rules (the
    default ones add the start in step and lifting as a neighbour lands): once no two neighbours
    are in the air they never are again; legs only lift with both neighbours down; every foot
    stays reachable; swing feet are above the ground and stance feet on it."""
    p = GaitParams(step_length=0.005, max_restrictedness=max_r)
    g = start([k + 1 for k, m in enumerate(start_modes) if m], params=p, hold=hold,
              rules=R_ONLY if rules_ == 'restrictedness alone' else FreeRules())
    pairs = adjacent_swings(g.modes)
    modes = g.modes
    for vx, vy, wz in commands:
        n = math.hypot(vx, vy) + abs(wz) * 0.24
        step = BodyStep(0.005 * vx / max(n, 1), 0.005 * vy / max(n, 1), 0.005 * wz / max(n, 1) / 0.24)
        for _ in range(60):
            out = g.step(step)
            now = adjacent_swings(out.modes)
            assert now <= pairs
            pairs = now
            lifted = (modes == STANCE) & (out.modes == SWING)
            for k in np.flatnonzero(lifted):
                assert out.modes[(k + 1) % 6] == STANCE and out.modes[k - 1] == STANCE
            assert np.all(out.feet[out.modes == STANCE, 2] == GROUND)
            assert np.all(out.feet[:, 2] >= GROUND)
            assert inverse_kinematics(out.feet).reachable.all()
            assert np.all(np.isfinite(out.restrictedness))
            modes = out.modes


def test_preview_does_not_change_the_gait():
    g = start((1, 3))
    g.step(FWD)
    before = (g.feet, g.modes, g.cycle, g.lru)
    pv = g.preview(BodyStep(0.003, 0.001, 0.0))
    after = (g.feet, g.modes, g.cycle, g.lru)
    for a, b in zip(before, after):
        np.testing.assert_array_equal(a, b)
    out = g.step(BodyStep(0.003, 0.001, 0.0))
    np.testing.assert_array_equal(out.feet, pv.feet)
    np.testing.assert_array_equal(out.modes, pv.modes)
    out2 = g.step(BodyStep(float('nan'), 0.0, 0.0))      # a bad step: the body stays
    assert g.body_moved.is_zero() and np.all(np.isfinite(out2.feet))


def test_restrictedness_under_a_body_posture():
    """With ``posture`` set, R reads the joint angles the legs really have under it (the body
    rolled 0.15 rad: the legs on the low and the high side are more restricted)."""
    from tigerbug.body import BodyPose
    g = start()
    g.step(BodyStep())
    np.testing.assert_allclose(g.restrictedness_values, 0.4)
    g.posture = BodyPose(roll=0.15)
    out = g.step(BodyStep())
    q = inverse_kinematics(BodyPose(roll=0.15).feet_in_body(out.feet)).angles
    from tigerbug.restrictedness import parameter_restrictedness
    joints = sum(parameter_restrictedness(q[:, i], lo, hi)
                 for i, (lo, hi) in enumerate(((-1.05, 1.05), (-0.785, 0.785), (-0.785, 0.785))))
    np.testing.assert_allclose(out.restrictedness, joints + 0.1)          # distances unchanged
    assert out.restrictedness[1] > 0.6 and out.restrictedness[4] > 0.6


def test_a_restricted_leg_moved_by_an_exception_is_never_carried_out_of_reach():
    """Found by hypothesis: leg 2 deep in its restricted zone (R 1.35), moved because others made
    its R fall a little (move_while_relieved), was carried 2.8 mm out of reach after a reversal.
    Such a leg is blocked instead; with hold='body' the body waits."""
    p = GaitParams(step_length=0.005, max_restrictedness=0.75)
    g = start([2], params=p, hold='body', rules=R_ONLY)
    for vx, vy in ((0.25, 0.25), (-1.0, 0.0)):
        n = max(math.hypot(vx, vy), 1.0)
        for _ in range(60):
            out = g.step(BodyStep(0.005 * vx / n, 0.005 * vy / n, 0.0))
            assert inverse_kinematics(out.feet).reachable.all(), (g.cycle, out.restrictedness)
    assert g.cycle == 120
