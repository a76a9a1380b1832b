"""Each rule of the free gait beyond the thesis is one switch (tigerbug.gait.free_rules.FreeRules)
that changes what it says, and the thesis preset is the thesis' literal reading."""
from dataclasses import fields, replace

import numpy as np
import pytest

from tigerbug.gait.base import SWING, BodyStep, GaitParams
from tigerbug.gait.free import FreeGait
from tigerbug.gait.free_rules import FreeRules, rule_fields
from tigerbug.workspace import home_feet

HOME = home_feet()
FWD = BodyStep(0.005, 0.0, 0.0)
STILL = np.zeros(6, dtype=np.uint8)


def R(**kw) -> FreeRules:
    """The default rules with ``kw``, the two that take the lifts out of the restrictedness rules'
    hands off (start_in_step, follow_landing: their own tests below) unless given."""
    return FreeRules(**{'start_in_step': False, 'follow_landing': False, **kw})


def gait(feet=HOME, modes=STILL, rules="default", progress=None, **p):
    params = GaitParams(**{'step_length': 0.005, **p})
    return FreeGait(feet, modes, params, rules=rules, swing_progress=progress)


def first_lift(g, step=FWD, limit=80):
    for i in range(limit):
        out = g.step(step)
        if out.modes.any():
            return i, np.flatnonzero(out.modes).tolist()
    return None, []


def test_thesis_preset_is_every_switch_at_the_thesis_reading():
    th = FreeRules.thesis()
    assert th == FreeRules.preset('thesis') and FreeRules() == FreeRules.preset('default')
    assert th.near_band == 0.0 and th.priority == 'lru'
    assert not (th.yield_to_restricted or th.stagger or th.move_while_relieved or th.landing_clamp
                or th.wait_unsupported or th.follow_landing or th.start_in_step)
    # every rule beyond the thesis differs between the presets, except the LRU reading (kept),
    # the faster swing (off by default: at 1.5 the gait no longer settles into a tripod) and the
    # floor of follow_landing (0 in both)
    assert set(FreeRules().differences(th)) == {f.name for f in fields(FreeRules)} - {
        'priority', 'swing_pace', 'follow_floor'}
    assert [f[0] for f in rule_fields()] == [f.name for f in fields(FreeRules)]
    with pytest.raises(ValueError):
        FreeRules.preset('fielding')
    with pytest.raises(ValueError):
        FreeRules(priority='random')
    with pytest.raises(ValueError):
        FreeRules(near_band=-0.1)
    with pytest.raises(ValueError):
        FreeRules().with_values({'hurry': True})
    # the rules travel in GaitParams and change between cycles
    g = gait(rules=None)
    assert g.rules == FreeRules()
    g.set_params(GaitParams(step_length=0.005, free_rules=th))
    assert g.rules == th
    assert FreeGait(HOME, STILL, rules='thesis').rules == th


def test_near_band_lifts_before_the_maximum_the_thesis_at_it():
    early, _ = first_lift(gait(rules=R(near_band=0.15)))
    at_max, _ = first_lift(gait(rules=R(near_band=0.0)))
    assert early is not None and at_max is not None and early < at_max


def test_priority_orders_the_legs_checked():
    """Turning in place all six legs are alike: the first leg checked lifts with its tripod."""
    turn = BodyStep(0.0, 0.0, 0.02)
    base = R(yield_to_restricted=False, stagger=False)
    _, lru = first_lift(FreeGait(HOME, STILL, GaitParams(step_length=0.005), rules=base,
                                 lru_order=[1, 0, 2, 3, 4, 5]), turn)
    _, fixed = first_lift(FreeGait(HOME, STILL, GaitParams(step_length=0.005),
                                   rules=replace(base, priority='fixed'), lru_order=[1, 0, 2, 3, 4, 5]),
                          turn)
    assert lru == [1, 3, 5] and fixed == [0, 2, 4]
    # adaptive: the most restricted goes first whatever the LRU says
    feet = HOME.copy()
    feet[0, 0] -= 0.040                      # legs 1 and 2 behind, leg 2 the more restricted
    feet[1, 0] -= 0.045
    _, adaptive = first_lift(FreeGait(feet, STILL, GaitParams(step_length=0.005, max_restrictedness=0.7),
                                      rules=replace(base, priority='adaptive')))
    _, lru2 = first_lift(FreeGait(feet, STILL, GaitParams(step_length=0.005, max_restrictedness=0.7),
                                  rules=base))
    assert 1 in adaptive and 0 not in adaptive and 0 in lru2 and 1 not in lru2


def test_yield_to_the_more_restricted_neighbour():
    feet = HOME.copy()
    feet[3, 0] -= 0.030                     # legs 4 and 5 behind, 5 (checked later) more restricted
    feet[4, 0] -= 0.050
    p = dict(max_restrictedness=0.7)
    _, yielding = first_lift(gait(feet, rules=R(stagger=False), **p))
    _, lru = first_lift(gait(feet, rules=R(stagger=False, yield_to_restricted=False), **p))
    assert 4 in yielding and 3 not in yielding
    assert 3 in lru and 4 not in lru


def test_stagger_keeps_opposite_legs_apart():
    """Legs 1 and 4 turned ahead of the others alike (a start symmetric under a half turn)."""
    turn = BodyStep(0.0, 0.0, 0.02)
    feet = HOME.copy()
    feet[[0, 3]] = BodyStep(0.0, 0.0, 0.15).ground_motion(HOME)[[0, 3]]
    rules = R(yield_to_restricted=False, priority='fixed')
    _, together = first_lift(gait(feet, rules=replace(rules, stagger=False)), turn)
    _, apart = first_lift(gait(feet, rules=rules), turn)
    assert 0 in together and 3 in together
    assert not (0 in apart and 3 in apart)


def test_keep_moving_while_restrictedness_falls():
    """A leg that lands deep in its restricted zone moves once (the thesis) and then, under
    move_while_relieved, on while its R falls; without it, it is blocked after the first move."""
    out = {}
    for relieved in (True, False):
        p = GaitParams(step_length=0.005, max_restrictedness=0.45)
        feet = HOME.copy()
        feet[3, 2] += p.foot_height
        modes = np.array([0, 0, 0, 1, 0, 0], dtype=np.uint8)
        g = FreeGait(feet, modes, p, swing_progress=[0, 0, 0, 0.5, 0, 0],
                     rules=R(move_while_relieved=relieved))
        while g.modes[3] == SWING:
            g.step(FWD)
        xs = []
        for _ in range(3):
            g.step(FWD)
            xs.append(g.feet[3, 0])
        out[relieved] = np.diff(xs)
    assert np.all(out[True] < -0.004)              # moved every cycle
    assert np.all(out[False] == 0.0)               # moved once, then held


def test_landing_clamp_keeps_the_landing_within_reach():
    """Leg 1 in mid-swing 40 mm ahead of home, a 150 mm swing: it would land 115 mm ahead."""
    p = GaitParams(step_length=0.005, swing_distance=0.15)
    feet = HOME.copy()
    feet[0, 0] += 0.04
    feet[0, 2] += p.foot_height
    modes = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
    far = {}
    for clamp in (True, False):
        g = FreeGait(feet, modes, p, swing_progress=[0.5, 0, 0, 0, 0, 0],
                     rules=R(landing_clamp=clamp))
        while g.modes[0] == SWING:
            g.step(FWD)
        far[clamp] = float(np.hypot(*(g.feet[0, :2] - HOME[0, :2])))
    assert far[True] <= 0.055 + 1e-9 < far[False]


def test_wait_unsupported_holds_the_body_while_neighbours_are_in_the_air():
    feet = HOME.copy()
    modes = np.array([0, 0, 0, 1, 1, 0], dtype=np.uint8)
    feet[[3, 4], 2] += 0.03
    for wait, moved in ((True, False), (False, True)):
        g = FreeGait(feet, modes, GaitParams(step_length=0.005), swing_progress=[0, 0, 0, .5, .5, 0],
                     rules=R(wait_unsupported=wait))
        g.step(FWD)
        assert (not g.body_moved.is_zero()) == moved


def test_follow_landing_lifts_a_leg_as_its_neighbour_comes_down():
    """Leg 2 lands from mid-swing while its neighbours are far from the maximum: with the switch
    one of them lifts in the next cycle; without, none does."""
    feet = HOME.copy()
    feet[1, 2] += 0.03
    modes = np.array([0, 1, 0, 0, 0, 0], dtype=np.uint8)
    lifted = {}
    for follow in (True, False):
        g = FreeGait(feet, modes, GaitParams(step_length=0.005), swing_progress=[0, .5, 0, 0, 0, 0],
                     rules=R(follow_landing=follow))
        while g.modes[1] == SWING:
            g.step(FWD)
        out = g.step(FWD)
        lifted[follow] = bool(out.modes[0] or out.modes[2])
        assert out.restrictedness[[0, 2]].max() < 0.75
    assert lifted == {True: True, False: False}


def test_start_in_step_begins_a_walk_in_the_tripods_phase():
    """From standing at home one tripod takes a half step at once (30 mm, half as high), the other
    lifts the cycle after it has landed (a whole swing), then the tripod goes on: recognised at
    its 4th period (5.4.1) by cycle 90. Without the rule the first lift waits for restrictedness."""
    p = GaitParams(step_length=0.005)
    g = FreeGait(HOME, STILL, p)
    modes, feet = [], []
    for _ in range(100):
        out = g.step(FWD)
        modes.append(out.modes.copy())
        feet.append(out.feet.copy())
        sw = out.modes.astype(bool)
        assert not np.any(sw & np.roll(sw, -1))
    front = np.flatnonzero(modes[0]).tolist()
    assert front in ([0, 2, 4], [1, 3, 5])
    rear = sorted(set(range(6)) - set(front))
    half = next(i for i, m in enumerate(modes) if not m[front[0]])      # the cycle it lands
    assert half == 5 and not modes[half].any()          # 6 cycles of 5 mm: lands in the 6th
    assert np.flatnonzero(modes[half + 1]).tolist() == rear
    k = front[0]
    assert feet[half][k, 0] - HOME[k, 0] == pytest.approx(0.03, abs=1e-9)     # half a swing
    assert max(f[k, 2] for f in feet[:half]) - HOME[k, 2] == pytest.approx(p.foot_height / 2, abs=1e-3)
    assert g.pattern_name == 'tripod' and g.converged_cycle <= 90
    late, legs = first_lift(FreeGait(HOME, STILL, p, rules=replace(FreeRules(), start_in_step=False)))
    assert late > 5 and sorted(legs) not in ([0, 2, 4], [1, 3, 5])


def test_start_in_step_lets_the_starts_swings_land_first():
    """Legs 1 and 2 (neighbours, one of each tripod) start in mid-swing: nothing else lifts and
    the body waits until both are down; then one tripod takes its half step. Legs of one tripod
    in the air carry on, and the rest of that tripod joins them at once."""
    feet = HOME.copy()
    feet[[0, 1], 2] += 0.03
    g = FreeGait(feet, [1, 1, 0, 0, 0, 0], GaitParams(step_length=0.005),
                 swing_progress=[.5, .5, 0, 0, 0, 0])
    for i in range(6):
        out = g.step(FWD)
        assert not out.modes[2:].any(), (i, out.modes)
    assert not out.modes.any()
    out = g.step(FWD)
    assert np.flatnonzero(out.modes).tolist() in ([0, 2, 4], [1, 3, 5])
    feet = HOME.copy()
    feet[0, 2] += 0.03
    g = FreeGait(feet, [1, 0, 0, 0, 0, 0], GaitParams(step_length=0.005), swing_progress=[.5, 0, 0, 0, 0, 0])
    assert np.flatnonzero(g.step(FWD).modes).tolist() == [0, 2, 4]
