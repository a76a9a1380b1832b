"""The free gait with foot contact (issue 12), scripted contacts (tigerbug.gait.base.Footing):
touchdown early on an obstacle, search descent below the nominal ground, a hole (retry nearer
home, then give up: never in stance without ground), a stance foot that loses contact (R(contact)),
and the stability check that counts only the feet that touch."""
import numpy as np

from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait import make_gait
from tigerbug.gait.base import STANCE, SWING, BodyStep, Footing, GaitParams
from tigerbug.support import points_margin
from tigerbug.workspace import home_feet

GROUND = -0.106
FWD = BodyStep(0.004, 0.0, 0.0)
P = GaitParams()


def _gait(**kw):
    return make_gait('free', home_feet(ground_z=GROUND), np.zeros(6, np.uint8), P, ground_z=GROUND, **kw)


def _footing(g, contact):
    contact = np.asarray(contact, dtype=bool)
    return Footing(g.modes == STANCE, contact)


def _walk_until_swing(g, leg, contact_of=None, limit=400):
    """Walk (every foot touching unless ``contact_of``) until ``leg`` is in swing."""
    for _ in range(limit):
        c = np.ones(6, bool) if contact_of is None else contact_of(g)
        g.step(FWD, footing=_footing(g, c))
        if g.modes[leg] == SWING:
            return
    raise AssertionError(f'leg {leg + 1} never swung')


def test_a_swing_touching_down_early_lands_on_the_obstacle():
    g = _gait()
    _walk_until_swing(g, 0)
    z_obstacle = None
    for _ in range(60):
        air = g.feet[0, 2] - GROUND
        descending = g.swing_progress[0] >= 0.5
        c = np.ones(6, bool)
        c[0] = descending and air < 0.6 * P.foot_height     # an obstacle under the descending foot
        if c[0] and z_obstacle is None:
            z_obstacle = g.feet[0, 2]
        g.step(FWD, footing=_footing(g, c))
        if g.modes[0] == STANCE:
            break
    assert g.modes[0] == STANCE and z_obstacle is not None
    assert g.feet[0, 2] == z_obstacle > GROUND + 0.005      # landed where it touched, above the ground
    for _ in range(5):                                      # a stance foot stays on the obstacle
        g.step(FWD, footing=_footing(g, np.ones(6, bool)))
        if g.modes[0] == STANCE:
            assert g.feet[0, 2] == z_obstacle


def test_a_swing_without_ground_searches_down_and_lands_where_it_finds_it():
    g = _gait()
    _walk_until_swing(g, 0)
    depth = 0.012                                           # ground 12 mm below the nominal
    zs = []
    for _ in range(80):
        c = np.ones(6, bool)
        c[0] = g.modes[0] == STANCE or g.feet[0, 2] <= GROUND - depth + 1e-9
        g.step(FWD, footing=_footing(g, c))
        zs.append(g.feet[0, 2])
        if g.modes[0] == STANCE:
            break
    assert g.modes[0] == STANCE
    assert GROUND - depth - 0.005 < g.feet[0, 2] <= GROUND - depth + 1e-9
    below = [z for z in zs if z < GROUND - 1e-9]
    assert len(below) >= 3 and all(np.diff(below) <= 1e-12)        # it descended step by step


def test_a_hole_is_retried_nearer_home_then_given_up_never_stood_on():
    g = _gait()
    _walk_until_swing(g, 0)
    lift_x = g.lift_points[0, 0]
    no_ground = np.ones(6, bool)
    no_ground[0] = False                                    # leg 1 never finds ground
    lows, spans, gave_up = 0, [], []
    for _ in range(300):
        g.step(FWD, footing=_footing(g, no_ground))
        assert g.modes[0] == SWING                          # never in stance without ground
        assert g.feet[0, 2] >= GROUND - P.search_depth - 1e-9
        assert np.all(g.modes[[1, 5]] == STANCE)            # its neighbours stay down meanwhile
        lows += g.feet[0, 2] <= GROUND - P.search_depth + 1e-6
        spans.append(g._s.span[0])
        gave_up.append(bool(g._s.gave_up[0]))
        if gave_up[-1]:
            assert g._s.tries[0] == P.foothold_retries
            assert g.feet[0, 2] == GROUND + P.foot_height   # held up, its step given up
            assert abs(g.feet[0, 0] - lift_x) < P.swing_distance   # the retries aimed nearer
    assert set(np.round(spans, 6)) >= {1.0 / 2 ** k for k in range(1, P.foothold_retries + 1)}
    assert any(gave_up) and lows >= 1 + P.foothold_retries


def test_a_given_up_step_is_tried_again_and_lands_on_ground_found_later():
    """A leg held up over a hole tries its step again after ``search_wait`` cycles held (held for
    good, its neighbours could never lift: the walk stalled); where ground is found then, it
    lands there."""
    g = _gait()
    _walk_until_swing(g, 0)
    no_ground = np.ones(6, bool)
    no_ground[0] = False
    for _ in range(300):
        g.step(FWD, footing=_footing(g, no_ground))
        if g._s.gave_up[0]:
            break
    assert g._s.gave_up[0]
    held = 0
    while g._s.gave_up[0]:
        g.step(FWD, footing=_footing(g, no_ground))
        held += 1
        assert held <= P.search_wait + 1
    assert g.modes[0] == SWING and g._s.tries[0] == 0       # a new swing from where it was held
    for _ in range(60):                                     # ground under the foot from now on
        touches = g.feet[0, 2] <= GROUND + 1e-9
        c = np.ones(6, bool)
        c[0] = touches
        g.step(FWD, footing=_footing(g, c))
        if g.modes[0] == STANCE:
            break
    assert g.modes[0] == STANCE and g.feet[0, 2] <= GROUND + 1e-9


def test_a_stance_foot_that_loses_contact_is_restricted():
    ref, g = _gait(), _gait()
    for _ in range(5):
        ref.step(FWD, footing=_footing(ref, np.ones(6, bool)))
        g.step(FWD, footing=_footing(g, np.ones(6, bool)))
    lost = np.ones(6, bool)
    lost[3] = False                                         # leg 4, in stance and down, loses contact
    out_ref = ref.step(FWD, footing=_footing(ref, np.ones(6, bool)))
    out = g.step(FWD, footing=_footing(g, lost))
    assert out.modes[3] == STANCE
    r_contact = g.result.of('contact')
    scales = g.result.scales[g.result.names.index('contact')]
    assert scales[3] == 1.0 and scales.sum() == 1.0 and r_contact[3] == 1.0
    np.testing.assert_allclose(out.restrictedness - out_ref.restrictedness, np.eye(6)[3], atol=1e-12)
    blind = _gait()                                         # blind: R(contact) never counts
    for _ in range(6):
        blind.step(FWD)
    assert blind.result.scales[blind.result.names.index('contact')].sum() == 0.0


def test_the_stability_check_counts_only_feet_that_touch():
    """Legs 2, 4, 6 (0-based 1, 3, 5) have lost contact: the other three are the only support, so
    none of them may lift (two feet are no polygon), while the blind gait lifts them."""
    g = _gait()
    contact = np.array([True, False, True, False, True, False])
    lifted = set()
    for _ in range(200):
        before = g.modes
        out = g.step(FWD, footing=Footing(g.modes == STANCE, contact))
        lifted |= {int(k) for k in np.flatnonzero((before == STANCE) & (out.modes == SWING))}
    assert not lifted & {0, 2, 4}
    blind = _gait()
    lifted_blind = set()
    for _ in range(200):
        before = blind.modes
        out = blind.step(FWD)
        lifted_blind |= {int(k) for k in np.flatnonzero((before == STANCE) & (out.modes == SWING))}
    assert lifted_blind & {0, 2, 4}


def test_the_controller_margin_counts_only_touching_feet():
    ctl = Controller(ControllerConfig(gait='free', stand_time=0.2, use_foot_contacts=True))
    ctl.request_stand()
    t = 0.0
    for _ in range(20):
        ctl.tick(t)
        t += 0.02
    contact = np.array([True, True, True, False, False, False])
    ctl.set_foot_contacts([True] * 6)
    for _ in range(10):
        ctl.set_cmd_vel(0.0, 0.0, 0.0, t)
        out = ctl.tick(t)
        t += 0.02
    ctl.set_foot_contacts(contact)
    ctl.set_cmd_vel(0.0, 0.0, 0.0, t)
    out = ctl.tick(t)
    xy = out.feet[contact, :2].tolist()
    assert out.stability_margin == points_margin(xy, (out.posture.x, out.posture.y)) < 0.0


def test_late_contacts_do_not_slow_the_free_gait_on_flat_ground():
    """Over DDS a foot contact arrives a cycle or more after the physics saw it. A swing at the
    nominal ground waits ``search_wait`` cycles for it before it searches deeper: with the contacts
    two cycles late the free gait walks as far as blind (before the wait: 0.59 m of 1.28 m)."""
    import collections

    from tigerbug.controller import Controller, ControllerConfig
    from tigerbug.sim import make_body

    def walk(delay):
        ctl = Controller(ControllerConfig(gait='free', stand_time=1.0, use_foot_contacts=True))
        body = make_body('mujoco', seed=2)
        ctl.request_stand()
        late = collections.deque()
        t, dt, x0 = 0.0, 0.02, None
        for _ in range(550):
            if t > 3.0:
                ctl.set_cmd_vel(0.1, 0.0, 0.0, t)
                x0 = float(body.state.position[0]) if x0 is None else x0
            s = body.step(ctl.tick(t).angles.reshape(18), dt)
            late.append((s.contacts.copy(), s.forces.copy()))
            if delay is not None and len(late) > delay:
                ctl.set_foot_contacts(*late.popleft())
            t += dt
        assert s.falls == 0
        return float(s.position[0]) - x0

    blind = walk(None)
    assert blind > 0.7
    assert walk(2) > 0.9 * blind


def test_with_contact_the_stance_strokes_stay_centred_on_home():
    # With contact a leg lifts only once its neighbours' touchdown is complete: it stands a cycle
    # or more longer than it swung, and swings landing from their lift points walked the strokes
    # backwards (kinematic body: stance feet 40 mm behind home on average, the support polygon
    # behind the centre of mass). A swing's first try lands half a swing ahead of home instead.
    from tigerbug.experiment import run_walk
    from tigerbug.kinematics import foot_positions
    r = run_walk('free', GaitParams(step_length=0.006), BodyStep(0.006, 0.0, 0.0), cycles=240,
                 physics='kinematic', contacts=True, hold_time=0.5)
    home = home_feet(ground_z=GROUND)
    offsets = [foot_positions(q)[k, 0] - home[k, 0]
               for q, m in zip(r.traces['angles'][80:], r.traces['modes'][80:])
               for k in range(6) if m[k] == STANCE]
    assert r.distance > 1.0 and r.falls == 0
    assert abs(float(np.mean(offsets))) < 0.01
    assert max(abs(float(np.min(offsets))), float(np.max(offsets))) < P.swing_distance
