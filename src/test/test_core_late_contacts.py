"""Late foot contacts matched by stamp (issue 12): over DDS a foot_contacts reading arrives cycles
after the physics state it describes. The controller attributes it by its stamp to the newest
cycle whose joint targets the state can already reflect (``tigerbug.control.touchdown``,
``Footing.lag``) and the free gait judges it against the legs as they were commanded then: a
contact measured before a swing lifted (or in its ascent) is no touchdown, a late real touchdown
is taken where the foot was when it touched, a descending foot is not pushed on into the ground
while its contact is on its way, readings too old are ignored. Scripted, stamped contacts."""
import collections

import numpy as np
import pytest

from tigerbug.control.touchdown import NO_CONTACT_WAIT, Touchdown
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait import make_gait
from tigerbug.gait.base import STANCE, SWING, BodyStep, Footing, GaitParams
from tigerbug.workspace import home_feet

GROUND = -0.106
FWD = BodyStep(0.004, 0.0, 0.0)
P = GaitParams()
RATE = 50.0
DT = 1.0 / RATE
STANCE6 = np.zeros(6, np.uint8)


def _touchdown(**kw):
    kw.setdefault('latency', 0.04)
    kw.setdefault('max_age', 0.3)
    return Touchdown(RATE, 9.52, 0.02, 0.2, **kw)


def _observe(td, cycles, modes=STANCE6, start=0):
    """``cycles`` cycles observed, cycle i stamped i * DT."""
    for i in range(start, start + cycles):
        td.observe(np.zeros((6, 3)), modes, i * DT)
    return start + cycles


def test_a_stamped_reading_is_of_the_newest_cycle_its_state_can_reflect():
    td = _touchdown()
    n = _observe(td, 10)                          # cycles 0..9, the last stamped 0.18 s
    td.set_contacts([True] * 6, stamp=9 * DT + 0.005)       # 5 ms after the last targets
    f = td.footing(0.0)
    assert f.lag == 2                             # of cycle 7: stamped 0.14 <= 0.185 - 0.04
    _observe(td, 1, start=n)                      # one more cycle, no new reading: one more late
    assert td.footing(0.0).lag == 3
    td.set_contacts([True] * 6)                   # unstamped: of the last cycle
    assert td.footing(0.0).lag == 0


def test_readings_older_than_the_one_held_or_the_window_are_ignored():
    td = _touchdown()
    _observe(td, 30)                              # the last stamped 0.58 s
    half = [True, True, True, False, False, False]
    td.set_contacts(half, stamp=29 * DT)
    assert td.footing(0.0).contact.tolist() == half
    td.set_contacts([True] * 6, stamp=28 * DT)    # older than the one held: ignored
    assert td.footing(0.0).contact.tolist() == half
    td2 = _touchdown()
    _observe(td2, 30)
    td2.set_contacts(half, stamp=29 * DT - 0.35)  # describes a state 0.35 s before the targets
    assert td2.footing(0.0).blind                 # (max_age 0.3 s): ignored, nothing held: blind
    td3 = _touchdown()
    _observe(td3, 1)
    td3.set_contacts(half, stamp=-0.01)           # before every cycle kept
    assert td3.footing(0.0).blind
    with pytest.raises(ValueError):
        td3.set_contacts(half, stamp=float('nan'))


def test_the_held_reading_goes_stale_once_it_is_older_than_the_window():
    td = _touchdown()
    n = _observe(td, 10)
    td.set_contacts([True] * 6, stamp=n * DT)
    assert not td.footing(0.0).blind
    _observe(td, 20, start=n)                     # targets stamped 0.38 s after the state it describes
    assert td.footing(0.0).blind


def test_a_contact_measured_before_a_leg_was_commanded_down_is_not_its_touchdown():
    """Leg 1 lifts (cycles 10-19) and is commanded down at cycle 20. A reading of cycle 9 (its
    stance before the lift) that arrives after the landing says it touches: no touchdown. A
    reading of cycle 20 does."""
    td = _touchdown()
    n = _observe(td, 10)
    swing = STANCE6.copy()
    swing[0] = SWING
    n = _observe(td, 10, swing, start=n)          # cycles 10..19 in swing
    n = _observe(td, 3, start=n)                  # commanded down at cycle 20; last cycle 22
    td.set_contacts([True] * 6, stamp=9 * DT + 0.04)       # of cycle 9: the stance it lifted from
    f = td.footing(n * DT)
    assert f.lag == 13 and not f.down[0] and f.down[1:].all()
    td.set_contacts([True] * 6, stamp=20 * DT + 0.04)      # of cycle 20: commanded down
    f = td.footing(n * DT)
    assert f.lag == 2 and f.down[0]


def test_unstamped_contacts_count_as_before():
    """Without stamps a reading is of the last cycle: a stance leg touching is down at once."""
    td = Touchdown(RATE, 9.52, 0.02, 0.2)
    swing = STANCE6.copy()
    swing[0] = SWING
    td.observe(np.zeros((6, 3)), swing)
    td.observe(np.zeros((6, 3)), STANCE6)
    td.set_contacts([True] * 6)
    f = td.footing(0.0)
    assert f.lag == 0 and f.down.all()
    td.set_contacts([True] + [False] * 5)
    td.observe(np.zeros((6, 3)), STANCE6)
    assert td.footing(0.0).down[0]
    assert NO_CONTACT_WAIT > 0


def test_the_controller_passes_the_stamps_through():
    ctl = Controller(ControllerConfig(gait='free', stand_time=0.2, use_foot_contacts=True,
                                      foot_contacts_latency=0.04))
    ctl.request_stand()
    t = 0.0
    for _ in range(30):
        ctl.tick(t, 100.0 + t)                    # the targets' stamps: another clock
        t += DT
    # a state 55 ms before the last targets: of the targets stamped 95 ms before them or earlier
    ctl.set_foot_contacts([True] * 6, [5.0] * 6, 100.0 + t - DT - 0.055)
    ctl.set_cmd_vel(0.0, 0.0, 0.0, t)
    ctl.tick(t, 100.0 + t)
    assert ctl.footing is not None and ctl.footing.lag == 5


# ---- the free gait ----

def _gait():
    return make_gait('free', home_feet(ground_z=GROUND), np.zeros(6, np.uint8), P, ground_z=GROUND)


def _walk(g, delay, ground_of, cycles, labelled=True):
    """Walk ``g`` with the contacts of ``ground_of(g)`` (the true contacts of the feet as
    commanded) reaching it ``delay`` cycles late; the Footing says so (``lag``) unless not
    ``labelled``. Yields each cycle's (feet, modes) after it."""
    history = collections.deque(maxlen=delay + 1)
    for _ in range(cycles):
        history.append(ground_of(g))
        contact = history[0]
        out = g.step(FWD, footing=Footing(g.modes == STANCE, contact, lag=len(history) - 1 if labelled else 0))
        yield out.feet.copy(), out.modes.copy()


def _flat(g):
    """Flat ground at the nominal height: a foot touches when it is down there."""
    return g.feet[:, 2] <= GROUND + 1e-9


@pytest.mark.parametrize('delay', [2, 4])
def test_a_stale_contact_of_the_stance_a_swing_lifted_from_is_no_touchdown(delay):
    """On flat ground every swing lands on the nominal ground when its contacts, however late,
    carry their lag; read as on time, the stance contact a late reading still shows is taken for
    a touchdown in the swing's descending half and the foot lands in the air (4 cycles late)."""
    g = _gait()
    landed_z = []
    prev = g.modes
    for feet, modes in _walk(g, delay, _flat, 300):
        landed_z += [feet[k, 2] for k in np.flatnonzero((prev == SWING) & (modes == STANCE))]
        prev = modes
    assert len(landed_z) > 20
    assert max(landed_z) <= GROUND + 1e-9
    if delay == 4:
        g = _gait()
        prev = g.modes
        high = []
        for feet, modes in _walk(g, delay, _flat, 300, labelled=False):
            high += [feet[k, 2] for k in np.flatnonzero((prev == SWING) & (modes == STANCE))]
            prev = modes
        assert max(high) > GROUND + 0.01       # the unlabelled reading: landed in the air


@pytest.mark.parametrize('delay', [2, 4])
def test_a_late_real_touchdown_is_taken_where_the_foot_touched(delay):
    """An obstacle 12 mm high under leg 1's landing: its contact arrives ``delay`` cycles late.
    The swing lands at the height it was commanded to when it touched, and is never sent further
    into the obstacle than ``contact_overshoot`` (or one step of its arc) while the contact is on
    its way."""
    top = GROUND + 0.012
    g = _gait()
    state = {'swing': False}

    def ground(g):
        c = _flat(g)
        c[0] = g.feet[0, 2] <= top + 1e-9 if state['swing'] else c[0]
        return c

    z = []
    prev = g.modes
    landed = None
    for feet, modes in _walk(g, delay, ground, 400):
        if modes[0] == SWING:
            state['swing'] = True
        if state['swing']:
            z.append(feet[0, 2])
        if state['swing'] and prev[0] == SWING and modes[0] == STANCE:
            landed = feet[0, 2]
            break
        prev = modes
    assert landed is not None
    step = np.pi * P.foot_height / 10             # at most a tenth of the swing a cycle here
    assert top - step <= landed <= top + 1e-9
    assert min(z) >= top - max(P.contact_overshoot, step) - 1e-9


def test_on_time_contacts_are_judged_as_before():
    """lag 0: the same walk as a Footing without a lag (the default)."""
    a, b = _gait(), _gait()
    for _ in range(200):
        c = _flat(a)
        fa = a.step(FWD, footing=Footing(a.modes == STANCE, c))
        fb = b.step(FWD, footing=Footing(b.modes == STANCE, _flat(b), lag=0))
        assert np.array_equal(fa.feet, fb.feet) and np.array_equal(fa.modes, fb.modes)


def test_run_walk_stamps_its_late_contacts():
    """run_walk(contact_delay=k): the contacts carry the body's time; stamp-matched, contacts two
    cycles late walk flat ground at least 80 % as far as on time (kinematic body)."""
    from tigerbug.experiment import run_walk
    kw = dict(gait='free', command=BodyStep(0.005, 0.0, 0.0), cycles=200, physics='kinematic', contacts=True,
              hold_time=0.2, traces=False)
    on_time, late = run_walk(**kw), run_walk(**kw, contact_delay=2)
    assert late.falls == 0 and late.distance > 0.8 * on_time.distance
