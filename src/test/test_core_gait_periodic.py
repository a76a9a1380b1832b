"""The periodic gait generator: tripod, ripple and wave as duty factor + phase offsets of one
generator (thesis 4.2.1 Eq. 10, 6.1.1), walking omnidirectionally (5.2)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.gait import GAITS, gait_names, make_gait
from tigerbug.gait.base import STANCE, SWING, BodyStep, GaitParams, stability_margin
from tigerbug.gait.periodic import PATTERNS, RIPPLE, TRIPOD, WAVE, PeriodicGait, PeriodicPattern
from tigerbug.gait.swing import swing_height
from tigerbug.workspace import home_feet

GROUND = -0.106
HOME = home_feet()
ALL_STANCE = np.zeros(6, dtype=np.uint8)
NEIGHBOURS = [(k, (k + 1) % 6) for k in range(6)]


def capped(gait, bs: BodyStep, step_length=0.006) -> BodyStep:
    """What the controller does: no foot faster than step_length nor than the gait can swing."""
    travel = gait.foot_travel(bs).max()
    cap = min(step_length, gait.max_travel_per_cycle())
    k = 1.0 if travel <= cap else cap / travel
    return BodyStep(bs.dx * k, bs.dy * k, bs.dyaw * k)


def walk(gait, steps, check=None):
    """Step ``gait`` through ``steps``, checking the invariants every cycle; returns the log."""
    log = []
    prev_feet, prev_modes = gait.feet, gait.modes
    for bs in steps:
        bs = capped(gait, bs)
        out = gait.step(bs)
        moved = gait.body_moved
        # stance feet that stayed in stance moved rigidly, exactly opposite the body
        both = (prev_modes == STANCE) & (out.modes == STANCE)
        if np.any(both):
            np.testing.assert_allclose(out.feet[both], moved.ground_motion(prev_feet)[both], atol=1e-12)
        assert np.all(out.feet[out.modes == STANCE, 2] == pytest.approx(GROUND))
        air = out.modes == SWING
        assert not any(air[a] and air[b] for a, b in NEIGHBOURS), out.modes
        assert np.count_nonzero(~air) >= 3
        assert np.all(out.feet[air, 2] >= GROUND - 1e-12)
        # every foot moves continuously: no more than a quick swing's share per cycle, even for
        # commands that jump (the controller ramps them; its tests bound the joint speeds)
        assert np.max(np.linalg.norm(out.feet - prev_feet, axis=1)) < 0.04
        if check:
            check(out)
        log.append((bs, out))
        prev_feet, prev_modes = out.feet, out.modes
    return log


def test_three_gaits_are_parameter_sets_of_one_generator():
    assert set(PATTERNS) == {'tripod', 'ripple', 'wave'}
    assert TRIPOD.duty_factor == 0.5 and RIPPLE.duty_factor == pytest.approx(2 / 3)
    assert WAVE.duty_factor == pytest.approx(5 / 6)
    for name in PATTERNS:
        g = make_gait(name, HOME, ALL_STANCE)
        assert type(g) is PeriodicGait and g.name == name
    # tripod: the two tripods half a cycle apart
    assert len(set(np.round(np.array(TRIPOD.offsets)[[0, 2, 4]], 9))) == 1
    assert (TRIPOD.offsets[1] - TRIPOD.offsets[0]) % 1.0 == pytest.approx(0.5)


@pytest.mark.parametrize('pattern', [TRIPOD, RIPPLE, WAVE], ids=lambda p: p.name)
def test_schedule_duty_factor_and_neighbours(pattern):
    phis = np.linspace(0, 1, 1200, endpoint=False)
    modes = np.array([pattern.scheduled_modes(p) for p in phis])
    # Eq. 10: each leg spends beta of the cycle in stance
    np.testing.assert_allclose((modes == STANCE).mean(axis=0), pattern.duty_factor, atol=2e-3)
    for m in modes:
        assert not any(m[a] and m[b] for a, b in NEIGHBOURS)
        assert np.count_nonzero(m == STANCE) >= 3
    in_air = {'tripod': 3, 'ripple': 2, 'wave': 1}[pattern.name]
    assert np.max(modes.sum(axis=1)) == in_air


def lift_offs(log):
    """(cycle, leg) of every lift-off in a log."""
    events = []
    prev = None
    for i, (_, out) in enumerate(log):
        if prev is not None:
            for k in np.flatnonzero((prev == STANCE) & (out.modes == SWING)):
                events.append((i, int(k) + 1))
        prev = out.modes
    return events


@pytest.mark.parametrize('name,order', [('tripod', None), ('ripple', [1, 3, 5, 2, 6, 4]),
                                        ('wave', [1, 2, 3, 4, 5, 6])])
def test_steady_walk_duty_factor_phase_order_and_stride(name, order):
    p = GaitParams(stride_length=0.05)
    g = make_gait(name, HOME, ALL_STANCE, p)
    log = walk(g, [BodyStep(0.004, 0.0, 0.0)] * 1500)
    steady = log[400:]
    modes = np.array([o.modes for _, o in steady])
    beta = PATTERNS[name].duty_factor
    np.testing.assert_allclose((modes == STANCE).mean(axis=0), beta, atol=0.04)
    events = [e for e in lift_offs(log) if e[0] >= 400]
    legs = [leg for _, leg in events]
    if name == 'tripod':
        groups = {}
        for i, leg in events:
            groups.setdefault(i, set()).add(leg)
        assert all(s in ({1, 3, 5}, {2, 4, 6}) for s in groups.values()), groups
        seq = [min(s) for _, s in sorted(groups.items())]
        assert all(a != b for a, b in zip(seq, seq[1:]))          # the tripods alternate
    else:
        start = legs.index(order[0])
        seq = legs[start:start + 12]
        assert seq == (order * 2)[:len(seq)], seq
        # the lift-offs are evenly spaced: 1/6 of the cycle apart
        times = [i for i, _ in events]
        gaps = np.diff(times)
        assert gaps.max() - gaps.min() <= 2
    # strides: the stance stroke of the leading foot is stride_length, centred on home
    k = 0
    on = [i for i, (_, o) in enumerate(log) if i >= 400 and o.modes[k] == STANCE]
    runs, cur = [], [on[0]]
    for i in on[1:]:
        if i == cur[-1] + 1:
            cur.append(i)
        else:
            runs.append(cur)
            cur = [i]
    run = runs[1]
    x = [log[i][1].feet[k, 0] for i in run]
    # sampled once a cycle: the stroke between touch-down and the last stance sample is up to
    # two cycles' motion (2 x 4 mm) short of the stride
    assert p.stride_length - 0.009 <= max(x) - min(x) <= p.stride_length + 0.001
    assert 0.5 * (max(x) + min(x)) == pytest.approx(HOME[k, 0], abs=0.005)


def test_swing_follows_eq14_in_a_steady_walk():
    g = make_gait('tripod', HOME, ALL_STANCE, GaitParams(foot_height=0.025))
    log = walk(g, [BodyStep(0.0, 0.003, 0.0)] * 400)
    k = 0
    first = next(i for i in range(101, len(log))
                 if log[i][1].modes[k] == SWING and log[i - 1][1].modes[k] == STANCE)
    seg = [first]
    while log[seg[-1] + 1][1].modes[k] == SWING:
        seg.append(seg[-1] + 1)
    lift = log[first][1].feet[k]            # the swing's start (its first sample: progress ~ 0)
    land = log[seg[-1] + 1][1].feet[k]
    total = math.hypot(*(land[:2] - lift[:2]))
    assert total > 0.03
    for i in seg:
        f = log[i][1].feet[k]
        s = math.hypot(*(f[:2] - lift[:2]))
        assert f[2] - GROUND == pytest.approx(swing_height(s, total, 0.025), abs=1e-3)
    assert max(log[i][1].feet[k, 2] for i in seg) == pytest.approx(GROUND + 0.025, abs=1e-3)


def test_stopping_finishes_swings_then_stands_still():
    g = make_gait('ripple', HOME, ALL_STANCE)
    walk(g, [BodyStep(0.002, 0.001, 0.003)] * 137)
    assert np.any(g.modes == SWING)
    log = walk(g, [BodyStep()] * 60)
    modes = np.array([o.modes for _, o in log])
    down = np.flatnonzero((modes == STANCE).all(axis=1))
    assert len(down) and down[0] <= g.params.max_swing_cycles + 1
    # nobody lifts while stopping, and once down nothing moves
    assert not lift_offs(log)
    still = np.array([o.feet for _, o in log[down[0]:]])
    assert np.ptp(still, axis=0).max() == 0.0
    assert not g.walking and g.pattern_name == ''


def test_zero_step_from_standing_does_nothing():
    g = make_gait('tripod', HOME, ALL_STANCE)
    log = walk(g, [BodyStep()] * 20)
    assert all(np.array_equal(o.feet, HOME) for _, o in log)


steps = st.tuples(st.floats(-0.006, 0.006), st.floats(-0.006, 0.006), st.floats(-0.03, 0.03)).map(
    lambda t: BodyStep(*t))
segments = st.lists(st.tuples(steps, st.integers(1, 50), st.sampled_from(['', 'tripod', 'ripple', 'wave'])),
                    min_size=1, max_size=6)


@settings(max_examples=40, deadline=None)
@given(start=st.sampled_from(['tripod', 'ripple', 'wave']), plan=segments,
       stride=st.floats(0.02, 0.08), height=st.floats(0.01, 0.04))
def test_direction_speed_and_gait_changes_mid_cycle(start, plan, stride, height):
    """Any sequence of commands and gait switches at any point of the cycle: stance feet rigid,
    >= 3 in stance, never two neighbours in the air, continuous feet, swings no higher than
    foot_height. (Reachability is the controller's: it scales the steps, see its tests.)"""
    p = GaitParams(stride_length=stride, foot_height=height)
    g = make_gait(start, HOME, ALL_STANCE, p)

    def apex(out):
        assert np.all(out.feet[:, 2] <= GROUND + height + 1e-9)

    for bs, n, switch in plan:
        if switch:
            before = g.feet
            g = make_gait(switch, g.feet, g.modes, p, ground_z=g.ground_z)
            np.testing.assert_array_equal(g.feet, before)           # a switch resets no leg
        walk(g, [bs] * n, apex)


def test_switch_mid_swing_continues_from_the_air():
    g = make_gait('tripod', HOME, ALL_STANCE)
    for _ in range(100):                      # walk until a tripod is high in the air
        walk(g, [BodyStep(0.004, 0, 0)])
        air = g.modes == SWING
        if np.any(air) and np.all(g.feet[air, 2] > GROUND + 0.015):
            break
    assert np.count_nonzero(air) == 3 and np.all(g.feet[air, 2] > GROUND + 0.015)
    w = make_gait('wave', g.feet, g.modes, g.params)
    assert w.ground_z == pytest.approx(GROUND)
    np.testing.assert_array_equal(w.modes, g.modes)
    log = walk(w, [BodyStep(0.0008, 0, 0)] * 300)
    # the tripod's swings land, then the wave takes over: one leg at a time
    assert max(np.count_nonzero(o.modes) for _, o in log[150:]) == 1
    assert w.converged_cycle > 0


def test_stability_margin_of_the_support_polygon():
    r = math.hypot(*HOME[0, :2])
    assert stability_margin(HOME, ALL_STANCE) == pytest.approx(r * math.cos(math.pi / 6))
    tripod = np.array([0, 1, 0, 1, 0, 1], dtype=np.uint8)         # stance 1, 3, 5
    assert stability_margin(HOME, tripod) == pytest.approx(r * 0.5)
    assert stability_margin(HOME, tripod, (r * 0.5, 0.0)) < stability_margin(HOME, tripod)
    assert stability_margin(HOME, tripod, (-r, 0.0)) < 0             # outside the triangle
    two = np.array([0, 0, 1, 1, 1, 1], dtype=np.uint8)
    assert stability_margin(HOME, two) < 0


def test_registry_builds_from_feet_and_modes_and_takes_new_gaits_in_one_line():
    assert {'tripod', 'ripple', 'wave'} <= set(gait_names())
    with pytest.raises(ValueError, match='unknown gait'):
        make_gait('gallop', HOME, ALL_STANCE)

    class Hold:
        name = 'hold'

        def __init__(self, feet, modes, params=None, model=None, *, ground_z=None):
            self._feet, self._modes, self.ground_z = np.array(feet), np.array(modes), ground_z

        feet = property(lambda self: self._feet)
        modes = property(lambda self: self._modes)

        def step(self, body_step):
            raise NotImplementedError

    GAITS['hold'] = Hold
    try:
        g = make_gait('hold', HOME, ALL_STANCE, GaitParams(), ground_z=GROUND)
        assert isinstance(g, Hold) and g.ground_z == GROUND and 'hold' in gait_names()
    finally:
        del GAITS['hold']


def test_pattern_validation():
    with pytest.raises(ValueError):
        PeriodicPattern('x', 1.0, (0,) * 6)
    with pytest.raises(ValueError):
        PeriodicPattern('x', 0.5, (0,) * 5)
    with pytest.raises(ValueError):
        PeriodicGait('tripod', np.full((6, 3), np.nan), ALL_STANCE)
