"""The lift rule (issue 18 point 4): a leg lifts only once both neighbours' touchdown is complete --
by foot contact where the controller has it, otherwise the servo lag bounded from the commanded
motion (tigerbug.control.touchdown) -- in every gait and across gait switches. Scripted contacts."""
import numpy as np
import pytest

from tigerbug.control.touchdown import Touchdown
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait import gait_names, make_gait
from tigerbug.gait.base import STANCE, SWING, BodyStep, Footing, GaitParams
from tigerbug.workspace import home_feet

GROUND = -0.106
FWD = BodyStep(0.003, 0.001, 0.004)
RATE = 50.0


def _neighbours(k):
    return ((k + 1) % 6, (k - 1) % 6)


@pytest.mark.parametrize('name', gait_names())
def test_no_gait_lifts_a_leg_next_to_an_incomplete_touchdown(name):
    """Legs 2 and 5 (0-based 1, 4) report their touchdown incomplete for 4 cycles after every
    landing: no neighbour of theirs lifts meanwhile, and the walk goes on (every leg still swings)."""
    g = make_gait(name, home_feet(ground_z=GROUND), np.zeros(6, np.uint8), GaitParams(), ground_z=GROUND)
    since = np.full(6, 99)                  # cycles since each leg's commanded touchdown
    swung = np.zeros(6, bool)
    for _ in range(600):
        modes = g.modes
        late = np.zeros(6, bool)
        late[[1, 4]] = since[[1, 4]] < 4
        down = (modes == STANCE) & ~late
        out = g.step(FWD, footing=Footing(down))
        lifted = (modes == STANCE) & (out.modes == SWING)
        for k in np.flatnonzero(lifted):
            assert all(down[j] for j in _neighbours(k)), (name, k, down)
        swung |= lifted
        landed = (modes == SWING) & (out.modes == STANCE)
        since = np.where(landed, 0, since + 1)
    assert swung.all(), (name, swung)


@pytest.mark.parametrize('name', gait_names())
def test_a_neighbour_never_down_keeps_the_legs_beside_it_on_the_ground(name):
    g = make_gait(name, home_feet(ground_z=GROUND), np.zeros(6, np.uint8), GaitParams(), ground_z=GROUND)
    down = np.ones(6, bool)
    down[2] = False                         # leg 3 never touches
    for _ in range(200):
        out = g.step(FWD, footing=Footing(down & (g.modes == STANCE), contact=down.copy()))
        assert out.modes[1] == STANCE and out.modes[3] == STANCE


def _controller(**kw):
    kw.setdefault('use_foot_contacts', True)     # off by default (the node's parameter)
    ctl = Controller(ControllerConfig(stand_time=0.2, **kw))
    ctl.request_stand()
    t = 0.0
    for _ in range(20):
        ctl.tick(t)
        t += 1.0 / RATE
    return ctl, t


def _walk(ctl, t, cycles, contacts_of=None, switch_every=0):
    """Walk with gait switches; yields (modes before, modes after, footing used) per cycle."""
    gaits = gait_names()
    out = None
    if contacts_of is not None:
        ctl.set_foot_contacts([True] * 6)   # standing: every foot down
    for i in range(cycles):
        if switch_every and i % switch_every == switch_every - 1:
            ctl.set_gait(gaits[(i // switch_every) % len(gaits)])
        ctl.set_cmd_vel(0.1, 0.03, 0.2, t)
        before = out.modes.copy() if out is not None else np.zeros(6, np.uint8)
        out = ctl.tick(t)
        if contacts_of is not None:
            ctl.set_foot_contacts(contacts_of(i, out.modes), [5.0] * 6)
        yield before, out.modes.copy(), ctl.footing
        t += 1.0 / RATE


def test_controller_with_contacts_lifts_only_next_to_touching_feet():
    """Scripted contacts: a foot reports contact only 6 cycles after its commanded touchdown. Across
    gait switches no leg lifts while a neighbour in stance has not touched yet."""
    ctl, t = _controller()
    landed_at = np.full(6, -100)
    state = {'prev': np.zeros(6, np.uint8)}

    def contacts(i, modes):
        landed_at[(state['prev'] == SWING) & (modes == STANCE)] = i
        state['prev'] = modes.copy()
        return (modes == STANCE) & (i - landed_at >= 6)

    lifts = 0
    waited = 0
    for before, after, footing in _walk(ctl, t, 900, contacts, switch_every=97):
        assert footing is not None and not footing.blind
        for k in np.flatnonzero((before == STANCE) & (after == SWING)):
            lifts += 1
            for j in _neighbours(k):
                assert footing.contact[j] and after[j] == STANCE, (k, j, footing)
        waited += int(np.sum((after == STANCE) & ~footing.down))
    assert lifts > 50 and waited > 0


def test_blind_controller_waits_the_servo_lag_after_a_touchdown():
    """No contacts: a leg lifts no sooner than ``touchdown_margin`` after its neighbours' commanded
    touchdown (their servos at the speed cap have reached it), across gait switches."""
    margin = 0.08
    ctl, t = _controller(touchdown_margin=margin)
    last_landing = np.full(6, -1e9)
    lifts = 0
    for i, (before, after, footing) in enumerate(_walk(ctl, t, 900, switch_every=89)):
        assert footing is not None and footing.blind
        for k in np.flatnonzero((before == STANCE) & (after == SWING)):
            lifts += 1
            for j in _neighbours(k):
                assert (i - last_landing[j]) / RATE >= margin + 1.0 / RATE - 1e-9, (i, k, j)
        last_landing[(before == SWING) & (after == STANCE)] = i
    assert lifts > 50


def test_stale_contacts_make_the_controller_blind_again():
    ctl, t = _controller(foot_contacts_timeout=0.1)
    ctl.set_foot_contacts([True] * 6)
    ctl.set_cmd_vel(0.05, 0.0, 0.0, t)
    ctl.tick(t)
    assert not ctl.footing.blind
    for _ in range(4):                      # 0.08 s: still fresh
        t += 1.0 / RATE
        ctl.set_cmd_vel(0.05, 0.0, 0.0, t)
        ctl.tick(t)
    assert not ctl.footing.blind
    for _ in range(2):
        t += 1.0 / RATE
        ctl.set_cmd_vel(0.05, 0.0, 0.0, t)
        ctl.tick(t)
    assert ctl.footing.blind                # 0.12 s old: stale
    ctl2, t2 = _controller(use_foot_contacts=False)
    ctl2.set_foot_contacts([False] * 6)
    ctl2.set_cmd_vel(0.05, 0.0, 0.0, t2)
    ctl2.tick(t2)
    assert ctl2.footing.blind               # use_foot_contacts false: blind whatever arrives


def test_touchdown_refuses_malformed_contacts_and_keeps_the_last():
    td = Touchdown(RATE, 9.52, 0.04, 0.2)
    td.set_contacts([True] * 6, [1.0] * 6)
    for bad in ([True] * 5, [True] * 7):
        with pytest.raises(ValueError):
            td.set_contacts(bad)
    with pytest.raises(ValueError):
        td.set_contacts([True] * 6, [1.0] * 5 + [float('nan')])
    td.observe(np.zeros((6, 3)), np.zeros(6, np.uint8))
    f = td.footing(0.0)
    assert f.contact.all() and f.force.tolist() == [1.0] * 6 and f.down.all()


def test_blind_touchdown_counts_the_servo_travel_at_the_speed_cap():
    """A commanded jump of 0.5 rad at 5 rad/s takes the model servo 0.1 s (5 cycles) to cover;
    then the margin (0.04 s, 2 cycles) passes: the leg is down from the 7th cycle on."""
    td = Touchdown(RATE, 5.0, 0.04, 0.2)
    stance = np.zeros(6, np.uint8)
    td.observe(np.zeros((6, 3)), stance)
    q = np.zeros((6, 3))
    q[0, 1] = 0.5
    downs = []
    for i in range(10):
        td.observe(q, stance)
        downs.append(bool(td.footing(i / RATE).down[0]))
    assert downs.index(True) == 6 and all(downs[6:])


@pytest.mark.parametrize('gait', ['ripple', 'free'])
def test_run_walk_feeds_the_body_contacts_to_the_gait(gait):
    """run_walk(contacts=True): each cycle's Footing comes from the body's contacts of the last
    step, so a leg lifts only once each neighbour has touched since its commanded touchdown (or has
    stood NO_CONTACT_WAIT past the blind bound without any contact): MuJoCo body, servo lag."""
    from tigerbug.control.touchdown import NO_CONTACT_WAIT
    from tigerbug.experiment import run_walk
    rate = 20.0
    r = run_walk(gait, command=BodyStep(0.004, 0.0, 0.01), cycles=200, physics='mujoco', contacts=True,
                 rate_hz=rate)
    modes, contacts = r.traces['modes'], r.traces['contacts']
    landed = np.zeros(6, int)
    lifts = 0
    for i in range(1, len(modes)):
        for k in np.flatnonzero((modes[i - 1] == STANCE) & (modes[i] == SWING)):
            lifts += 1
            for j in _neighbours(k):
                assert modes[i - 1][j] == STANCE, (i, k, j)
                touched = contacts[landed[j]:i, j].any()
                assert touched or (i - landed[j]) / rate >= NO_CONTACT_WAIT, (i, k, j)
        landed[(modes[i - 1] == SWING) & (modes[i] == STANCE)] = i
    assert lifts > 30 and r.falls == 0 and r.distance > 0.4, (lifts, r.falls, r.distance)
