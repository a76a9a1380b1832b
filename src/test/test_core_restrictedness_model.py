"""Restrictedness (thesis 4.4): Equation 11 per parameter with the smoothing of Equation 12, the
sum of Equation 13 with scale factors, TigerBug's parameter table (4.4.2), and adding a parameter
(a foot force sensor, R(f)) as one table entry (6.2.2 point 3)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.kinematics import inverse_kinematics
from tigerbug.model import TIGERBUG
from tigerbug.restrictedness import (ANTERIOR, POSTERIOR, LegReadings, Restrictedness, contact_parameter,
                                     RestrictednessParameter, parameter_restrictedness,
                                     standing_foot_distance, tigerbug_parameters, towards_scales)
from tigerbug.workspace import home_feet

HOME = home_feet()


def test_equation_11_and_12_values():
    # smoothing s: R = s at the centre of the range, 1 at both limits, growing beyond them
    for s in (0.001, 0.1, 0.4):
        r = parameter_restrictedness([-1.05, 0.0, 1.05, 1.2, -1.2], -1.05, 1.05, s)
        assert r[1] == pytest.approx(s)
        assert r[0] == pytest.approx(1.0) and r[2] == pytest.approx(1.0)
        assert r[3] > 1.0 and r[4] > 1.0
    # the closed form of Eq. 11 with eps = -ln(s) / half range: exp(eps (q - q_max)) above the centre
    q = 0.6
    eps = -math.log(0.1) / 1.05
    assert parameter_restrictedness(q, -1.05, 1.05, 0.1) == pytest.approx(math.exp(eps * (q - 1.05)))
    assert parameter_restrictedness(-q, -1.05, 1.05, 0.1) == pytest.approx(math.exp(-eps * (-q + 1.05)))
    # an off-centre range: the minimum sits at its centre
    assert parameter_restrictedness(0.3, 0.1, 0.5, 0.1) == pytest.approx(0.1)
    with pytest.raises(ValueError):
        parameter_restrictedness(0.0, -1.0, 1.0, 0.0)
    with pytest.raises(ValueError):
        parameter_restrictedness(0.0, -1.0, 1.0, 1.0)
    with pytest.raises(ValueError):
        parameter_restrictedness(0.0, 1.0, 1.0, 0.1)


def test_smoothing_sets_how_abruptly_restrictedness_takes_effect():
    """Figures 13-15: 0.001 stays low and rises sharply near a limit, 0.4 is nearly linear."""
    q = np.linspace(0.0, 1.05, 50)
    sharp, model, flat = (parameter_restrictedness(q, -1.05, 1.05, s) for s in (0.001, 0.1, 0.4))
    assert np.all(np.diff(sharp) > 0) and np.all(np.diff(model) > 0) and np.all(np.diff(flat) > 0)
    mid = 25                                           # half-way to the limit
    assert sharp[mid] < 0.04 < model[mid] < 0.35 < flat[mid]
    # the last step towards the limit is the largest share of the rise for the sharp model
    share = lambda r: (r[-1] - r[-2]) / (r[-1] - r[0])   # noqa: E731
    assert share(sharp) > share(model) > share(flat)
    # 0.4 is close to a straight line from 0.4 to 1
    assert np.max(np.abs(flat - (0.4 + 0.6 * q / 1.05))) < 0.08


@settings(max_examples=60, deadline=None)
@given(st.floats(-2.0, 2.0), st.floats(0.001, 0.9))
def test_symmetric_and_never_below_the_smoothing(q, s):
    a = parameter_restrictedness(q, -1.0, 1.0, s)
    b = parameter_restrictedness(-q, -1.0, 1.0, s)
    assert a == pytest.approx(b)
    assert a >= s - 1e-12


def test_tigerbug_table_and_minimum_of_a_leg():
    table = tigerbug_parameters()
    assert [p.name for p in table] == ['hip', 'knee', 'ankle', 'anterior', 'posterior']
    assert (table[0].minimum, table[0].maximum) == (-1.05, 1.05)            # Table 1
    assert (table[1].minimum, table[1].maximum) == (-0.785, 0.785)
    assert (table[2].minimum, table[2].maximum) == (-0.785, 0.785)
    d0 = standing_foot_distance()
    assert d0 == pytest.approx(0.239, abs=1e-6)
    assert (table[3].minimum + table[3].maximum) / 2 == pytest.approx(d0)   # least restricted standing
    r = Restrictedness()
    res = r.of_feet(HOME)
    # standing: every parameter at its centre, one of the two distances counts -> 4 x 0.1 (5.3.1)
    np.testing.assert_allclose(res.per_parameter, 0.1)
    np.testing.assert_allclose(res.total, 0.4)
    assert r.minimum_total() == pytest.approx(0.4)


def test_joint_parameters_read_the_inverse_kinematics():
    feet = HOME.copy()
    feet[:, 0] -= 0.04                                 # body 40 mm forward: stance feet 40 mm back
    res = Restrictedness().of_feet(feet)
    q = inverse_kinematics(feet).angles
    for i, name in enumerate(('hip', 'knee', 'ankle')):
        lim = TIGERBUG.joint_limits[i]
        np.testing.assert_allclose(res.of(name), parameter_restrictedness(q[:, i], lim.lower, lim.upper))
    assert np.all(res.total > 0.4)


def test_distance_parameter_towards_the_neighbour_the_leg_moves_to():
    """Eq. 13's s_k,m: the distance to the neighbour the leg moves away from gets scale 0."""
    feet = HOME.copy()
    motion = np.zeros((6, 3))
    motion[:, 1] = -0.005                              # every foot moves -y (the body walks +y)
    res = Restrictedness().of_feet(feet, motion)
    s_a, s_p = res.scales[3], res.scales[4]
    # leg 1 (at +x) moving -y approaches its posterior neighbour 6 (at -60 deg), leaves leg 2
    assert (s_a[0], s_p[0]) == (0.0, 1.0)
    # leg 3 (at 120 deg) moving -y approaches its anterior neighbour 4 (at 180 deg)
    assert (s_a[2], s_p[2]) == (1.0, 0.0)
    np.testing.assert_allclose(s_a + s_p, 1.0)
    # leg 1 moving -x approaches legs 2 and 6 alike: a tie is split
    motion[:] = 0.0
    motion[0, 0] = -0.005
    s_a, s_p = towards_scales(LegReadings(feet, np.zeros((6, 3)), motion))
    assert (s_a[0], s_p[0]) == (0.5, 0.5)
    # the scale decides what counts: a neighbour close on the side the leg leaves adds nothing
    feet2 = HOME.copy()
    feet2[1, :2] = HOME[0, :2] + 0.7 * (HOME[1, :2] - HOME[0, :2])   # leg 2 close to leg 1
    motion[:] = 0.0
    motion[0, 1] = -0.005                                         # leg 1 moves away from leg 2
    res_away = Restrictedness().of_feet(feet2, motion)
    motion[0, 1] = +0.005                                         # towards leg 2
    res_towards = Restrictedness().of_feet(feet2, motion)
    assert res_away.of('anterior')[0] > 0.15                      # the distance itself is restricted
    assert res_away.scales[3][0] == 0.0 and res_towards.scales[3][0] == 1.0
    assert res_towards.total[0] - res_away.total[0] == pytest.approx(
        res_away.of('anterior')[0] - res_away.of('posterior')[0])


def test_neighbour_indices():
    assert ANTERIOR.tolist() == [1, 2, 3, 4, 5, 0]
    assert POSTERIOR.tolist() == [5, 0, 1, 2, 3, 4]


def test_equation_13_sums_scaled_parameters():
    two = (RestrictednessParameter('a', 0.0, 2.0, lambda r: r.sensors['a']),
           RestrictednessParameter('b', 0.0, 2.0, lambda r: r.sensors['b'],
                                   scale=lambda r: np.full(6, 0.5)))
    r = Restrictedness(two, smoothing=0.1)
    a = np.linspace(0.0, 2.0, 6)
    b = np.full(6, 2.0)
    res = r.evaluate(LegReadings(HOME, np.zeros((6, 3)), sensors={'a': a, 'b': b}))
    expected = parameter_restrictedness(a, 0.0, 2.0) + 0.5 * parameter_restrictedness(b, 0.0, 2.0)
    np.testing.assert_allclose(res.total, expected)
    with pytest.raises(ValueError):
        Restrictedness(two + (two[0],))                        # duplicate names
    with pytest.raises(ValueError):
        RestrictednessParameter('bad', 1.0, 1.0, lambda r: r.feet[:, 0])


def test_adding_a_foot_force_sensor_is_one_entry():
    """6.2.2 point 3: a new sensor is its minimum, its maximum and how to read it."""
    base = Restrictedness()
    force = RestrictednessParameter('force', 0.0, 20.0, lambda r: r.sensors['foot_force'])   # N
    r = base.with_parameter(force)
    assert r.names == base.names + ('force',)
    assert r.minimum_total() == pytest.approx(0.5)
    reading = np.array([10.0, 10.0, 0.0, 20.0, 10.0, 1.0])   # leg 3 in the air, leg 4 overloaded
    res = r.of_feet(HOME, sensors={'foot_force': reading})
    old = base.of_feet(HOME)
    np.testing.assert_allclose(res.total - old.total, parameter_restrictedness(reading, 0.0, 20.0))
    assert res.total[2] == pytest.approx(1.4) and res.total[3] == pytest.approx(1.4)
    assert res.total[0] == pytest.approx(0.5)
    np.testing.assert_allclose(res.of('force'), parameter_restrictedness(reading, 0.0, 20.0))


def test_smoothing_is_configurable_and_validated():
    r = Restrictedness(smoothing=0.4)
    np.testing.assert_allclose(r.of_feet(HOME).total, 1.6)
    r.smoothing = 0.001
    np.testing.assert_allclose(r.of_feet(HOME).total, 0.004)
    for bad in (0.0, 1.0, -0.1, float('nan'), 'x'):
        with pytest.raises(ValueError):
            r.smoothing = bad


def test_the_thesis_table_with_contact_read_at_once_is_the_table_read_entry_by_entry():
    """The free gait's table (the thesis' and R(contact), ``with_parameter(contact_parameter())``)
    read in one pass gives, bit for bit, what its readers and scales give one by one."""
    at_once = Restrictedness(smoothing=0.2).with_parameter(contact_parameter())
    by_entry = Restrictedness(tigerbug_parameters() + (contact_parameter(),), smoothing=0.2)
    assert at_once._contact_row and not by_entry._thesis_table
    rng = np.random.default_rng(3)
    for _ in range(50):
        feet = HOME + rng.normal(0.0, 0.02, (6, 3))
        motion = rng.normal(0.0, 0.003, (6, 3))
        modes = rng.integers(0, 2, 6).astype(np.uint8)
        sensors = {'contact': rng.random(6) < 0.5} if rng.random() < 0.5 else None
        a = at_once.of_feet(feet, motion, modes, sensors=sensors)
        b = by_entry.of_feet(feet, motion, modes, sensors=sensors)
        assert a.names == b.names
        for x, y in ((a.total, b.total), (a.per_parameter, b.per_parameter), (a.scales, b.scales)):
            assert x.shape == y.shape and np.array_equal(x, y)


def _exactly(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 1e-9, 0.003, 0.05]), st.sampled_from([0.1, 0.2, 0.5]))
def test_thesis_totals_in_plain_floats_are_evaluate_bit_for_bit(seed, spread, smoothing):
    """``thesis_totals`` (the controller's Eq. 13, leg by leg in plain floats: math.exp, math.sqrt,
    abs(complex) for np.hypot, einsum's order of the squares) is ``evaluate``'s total to the bit;
    motion ties and a still leg (0.5 / 0.5) included, feet far apart and bunched up."""
    r = Restrictedness(smoothing=smoothing)
    rng = np.random.default_rng(seed)
    feet = HOME + rng.normal(0.0, rng.choice([0.001, 0.02, 0.1]), (6, 3))
    motion = rng.normal(0.0, spread, (6, 3)) if spread else np.zeros((6, 3))
    if rng.random() < 0.3:
        motion[rng.integers(0, 6)] = 0.0
    angles = rng.uniform(-2.0, 2.0, (6, 3))
    expected = r.evaluate(LegReadings(feet, angles, motion)).total
    assert _exactly(r.thesis_totals(feet, angles, motion), expected)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 1e-9, 0.003, 0.05]), st.sampled_from([0.1, 0.2, 0.5]),
       st.booleans(), st.sampled_from(['none', 'random', 'all', 'posture']))
def test_of_feet_totals_in_plain_floats_are_evaluate_bit_for_bit(seed, spread, smoothing, contact, sensed):
    """``of_feet`` with a motion (the free gait's call: the thesis' table, with R(contact) or not,
    blind or with contacts, under a posture; the motion an array or rows of floats) is ``evaluate``
    of the same readings to the bit: the totals computed leg by leg in plain floats, R per
    parameter and the scales on first use -- of the readings as they were, whatever the caller
    does to its arrays or the smoothing after."""
    r = Restrictedness(smoothing=smoothing)
    if contact:
        r = r.with_parameter(contact_parameter())
    rng = np.random.default_rng(seed)
    feet = HOME + rng.normal(0.0, rng.choice([0.001, 0.02, 0.1]), (6, 3))
    motion = rng.normal(0.0, spread, (6, 3)) if spread else np.zeros((6, 3))
    if rng.random() < 0.3:
        motion[rng.integers(0, 6)] = 0.0
    modes = rng.integers(0, 2, 6).astype(np.uint8)
    sensors = None if sensed in ('none', 'posture') else \
        {'contact': rng.random(6) < 0.5 if sensed == 'random' else np.ones(6, dtype=bool)}
    body_feet = feet + rng.normal(0.0, 0.005, (6, 3)) if sensed == 'posture' else None
    ik = inverse_kinematics(feet if body_feet is None else body_feet)
    expected = r.evaluate(LegReadings(feet, ik.angles, motion, modes, dict(sensors or {})))
    got = r.of_feet(feet, motion, modes, sensors=sensors, body_feet=body_feet)
    rows = r.of_feet(feet, [tuple(m) for m in motion.tolist()], modes, sensors=sensors, body_feet=body_feet)
    feet += 1.0
    motion += 1.0
    modes[:] = 1 - modes
    if sensors is not None:
        sensors['contact'][:] = ~sensors['contact']
    r.smoothing = 0.3
    assert got.names == expected.names
    for a, b in ((got.total, expected.total), (got.per_parameter, expected.per_parameter),
                 (got.scales, expected.scales), (rows.total, expected.total),
                 (rows.per_parameter, expected.per_parameter), (rows.scales, expected.scales)):
        assert _exactly(a, b)
    assert _exactly(got.ik.angles, ik.angles)


@pytest.mark.parametrize('feet_scale, angle', [(1e200, 0.1), (1.0, 1e10), (1e300, -1e300)])
def test_thesis_totals_beyond_the_largest_float_are_evaluate_too(feet_scale, angle):
    """Where a distance or an R overflows (np.hypot, np.exp: inf; the plain floats raise), the
    totals are evaluate's all the same."""
    r = Restrictedness()
    feet, angles = HOME * feet_scale, np.full((6, 3), angle)
    motion = np.full((6, 3), 0.001)
    with np.errstate(all='ignore'):
        assert _exactly(r.thesis_totals(feet, angles, motion), r.evaluate(LegReadings(feet, angles, motion)).total)


def test_thesis_totals_of_another_table_are_its_evaluate():
    r = Restrictedness(smoothing=0.2).with_parameter(contact_parameter())
    feet, motion = HOME + 0.01, np.full((6, 3), 0.001)
    angles, modes = inverse_kinematics(feet).angles, np.array([0, 1, 0, 0, 1, 0], np.uint8)
    assert _exactly(r.thesis_totals(feet, angles, motion, modes),
                    r.evaluate(LegReadings(feet, angles, motion, modes)).total)
