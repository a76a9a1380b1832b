"""Calibration: Equation B1, Tables B1/B2, Table 1 clamping, YAML errors naming the line."""
import math
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.model import JOINT_NAMES, TIGERBUG
from tigerbug.ssc32.calibration import Calibration, CalibrationError

# Appendix B, Table B1 (pins) and Table B2 (centre), copied from the thesis text.
TABLE_B1 = {1: (0, 1, 10), 2: (17, 18, 19), 3: (20, 21, 22), 4: (23, 24, 25), 5: (6, 7, 8), 6: (3, 4, 5)}
TABLE_B2_CENTRE = {1: (1500, 1470, 1500), 2: (1470, 1500, 1500), 3: (1500, 1475, 1500),
                   4: (1500, 1475, 1500), 5: (1570, 1500, 1500), 6: (1500, 1475, 1500)}


@pytest.fixture(scope='module')
def cal():
    return Calibration.default()


def test_default_is_the_thesis_tables(cal):
    assert cal.names == JOINT_NAMES
    for leg in range(1, 7):
        for k, joint in enumerate(('hip', 'knee', 'ankle')):
            j = cal.joint(f'leg{leg}_{joint}')
            assert j.channel == TABLE_B1[leg][k] == cal.channel(j.name)
            assert j.centre_us == TABLE_B2_CENTRE[leg][k]
            assert (j.min_us, j.max_us) == (1050, 1950)
            assert j.direction == 1 and j.offset_us == 0
            assert j.pwm_per_rad == 286.48
    assert sorted(cal.channels) == sorted(set(cal.channels))


@pytest.mark.parametrize('name,angle,pulse', [
    ('leg1_hip', 0.0, 1500), ('leg1_knee', 0.0, 1470), ('leg5_hip', 0.0, 1570),
    ('leg1_hip', 0.5, 1643),       # 1500 + 286.48 * 0.5 = 1643.24
    ('leg2_hip', -0.3, 1384),      # 1470 - 85.94 = 1384.06
    ('leg3_knee', 0.7, 1676),      # 1475 + 200.54 = 1675.54 -> 1676
    ('leg6_ankle', -0.78, 1277),   # 1500 - 223.45 = 1276.55 (at -0.785 see the rounding test)
])
def test_equation_b1(cal, name, angle, pulse):
    assert cal.to_pulse(name, angle) == pulse == round(286.48 * angle + cal.joint(name).centre_us)


def test_clamped_to_table1_limits_before_the_pulse(cal):
    # knee limit 0.785 rad (Table 1): 1.2 rad gives the pulse of 0.785, not of 1.2; 1470 + 224.89
    # rounds to 1695 us = 0.7854 rad, past the limit: the pulse inside it is 1694 us
    assert cal.to_pulse('leg1_knee', 1.2) == cal.to_pulse('leg1_knee', 0.785) == 1694
    assert cal.to_pulse('leg1_hip', -3.0) == cal.to_pulse('leg1_hip', -1.05) == 1200   # not 1199.2 -> 1199
    assert cal.joint('leg1_knee').clamps(1.2) and not cal.joint('leg1_knee').clamps(0.5)


def test_clamped_to_min_max_pulse_and_direction_offset(cal):
    tight = cal.with_joint('leg1_hip', min_us=1400, max_us=1600)
    assert tight.to_pulse('leg1_hip', 1.0) == 1600 and tight.to_pulse('leg1_hip', -1.0) == 1400
    flipped = cal.with_joint('leg2_knee', direction=-1, offset_us=12)
    assert flipped.to_pulse('leg2_knee', 0.2) == round(1500 + 12 - 286.48 * 0.2)
    assert flipped.to_angle('leg2_knee', flipped.to_pulse('leg2_knee', 0.2)) == pytest.approx(0.2, abs=0.002)


def test_inverse_and_widths(cal):
    for name in JOINT_NAMES:
        for a in (-0.7, 0.0, 0.33):
            assert cal.to_angle(name, cal.to_pulse(name, a)) == pytest.approx(a, abs=0.5 / 286.48 + 1e-9)
    assert math.isnan(cal.to_angle('leg1_hip', 0))
    widths = np.zeros(32)
    widths[10] = 1500 + 286.48 * 0.25          # leg1_ankle
    widths[6] = 1570                           # leg5_hip
    q = cal.angles_from_widths(widths)
    assert q.shape == (18,)
    assert q[JOINT_NAMES.index('leg1_ankle')] == pytest.approx(0.25)
    assert q[JOINT_NAMES.index('leg5_hip')] == 0.0
    assert np.isnan(q).sum() == 16
    with pytest.raises(ValueError):
        cal.angles_from_widths(np.zeros(18))


def test_yaml_round_trip_and_model_agreement(cal):
    again = Calibration.loads(cal.to_yaml())
    assert again == cal
    assert again.pwm_per_rad == TIGERBUG.pwm_per_rad


GOOD = Calibration.default().to_yaml()


def line_of(text, needle):
    """1-based number of the first non-comment line containing ``needle``."""
    return next(i for i, line in enumerate(text.splitlines(), 1)
                if needle in line and not line.lstrip().startswith('#'))


def refused(text):
    with pytest.raises(CalibrationError) as info:
        Calibration.loads(text, source='cal.yaml')
    return info.value


def test_yaml_unknown_joint_names_its_line():
    text = GOOD.replace('leg3_hip:', 'leg7_hip:')
    e = refused(text)
    assert e.line == line_of(text, 'leg7_hip') and "unknown joint 'leg7_hip'" in str(e)
    assert str(e).startswith(f'cal.yaml:{e.line}: ')


def test_yaml_duplicate_channel_names_both_lines():
    text = GOOD.replace('channel: 18', 'channel: 17')
    e = refused(text)
    assert e.line == line_of(text, 'leg2_knee')
    assert 'duplicate channel 17' in str(e) and 'leg2_hip' in str(e)
    assert f'line {line_of(text, "leg2_hip")}' in str(e)


def test_yaml_centre_outside_min_max():
    text = GOOD.replace('centre_us: 1570', 'centre_us: 1990')
    e = refused(text)
    assert e.line == line_of(text, 'leg5_hip') and 'centre_us 1990 is outside' in str(e)


def test_yaml_missing_key_and_missing_joint():
    lines = GOOD.splitlines()
    i = line_of(GOOD, 'leg4_knee') - 1
    lines[i] = lines[i].replace('min_us: 1050, ', '')
    text = '\n'.join(lines)
    e = refused(text)
    assert e.line == i + 1 and "leg4_knee: missing key 'min_us'" in str(e)
    text = '\n'.join(line for line in GOOD.splitlines() if 'leg6_ankle' not in line)
    e = refused(text)
    assert e.line == line_of(text, 'joints:') and 'missing leg6_ankle' in str(e)
    e = refused('pwm_per_rad: 286.48\n')
    assert "missing key 'joints'" in str(e)


def test_yaml_block_style_points_at_the_bad_value():
    text = textwrap.dedent('''\
        pwm_per_rad: 286.48
        joints:
          leg1_hip:
            channel: 0
            centre_us: 1500
            min_us: 1050
            max_us: 1950
            direction: 2
        ''')
    e = refused(text)
    assert e.line == 8 and 'direction must be 1 or -1' in str(e)


@pytest.mark.parametrize('mutate,line_needle,words', [
    (lambda t: t.replace('joints:', 'joints: [', 1), None, 'not valid YAML'),
    (lambda t: t.replace('pwm_per_rad: 286.48', 'pwm_per_rad: -3'), 'pwm_per_rad', 'us/rad in 100..2000'),
    (lambda t: t.replace('channel:  5', 'channel: 40'), 'leg6_ankle', 'channel must be an integer 0..31'),
    (lambda t: t.replace('leg1_knee:   {channel:  1, centre_us: 1470',
                         'leg1_knee:   {channel:  1, centre: 1470'), 'leg1_knee', "unknown key 'centre'"),
    (lambda t: t + '  leg1_hip: {channel: 9, centre_us: 1500, min_us: 1050, max_us: 1950}\n',
     '{channel: 9', 'leg1_hip given twice'),
    (lambda t: t.replace('pwm_per_rad:', 'pwm_per_radian:'), 'pwm_per_radian', "unknown key 'pwm_per_radian'"),
    (lambda t: t.replace('max_us: 1950, direction:  1, offset_us: 0}\n  leg1_knee',
                         'max_us: 1950, direction:  1, offset_us: 460}\n  leg1_knee'), 'leg1_hip', 'offset_us'),
    (lambda t: t.replace('centre_us: 1475', 'centre_us: 1475.5', 1), 'leg3_knee', 'must be an integer'),
])
def test_yaml_other_problems(mutate, line_needle, words):
    text = mutate(GOOD)
    e = refused(text)
    assert words in str(e), str(e)
    assert e.line is not None
    if line_needle is not None:
        assert e.line == line_of(text, line_needle), str(e)


def test_yaml_empty_and_unreadable(tmp_path):
    assert 'empty' in str(refused(''))
    with pytest.raises(CalibrationError) as info:
        Calibration.load(tmp_path / 'nope.yaml')
    assert 'nope.yaml' in str(info.value)
    f = tmp_path / 'cal.yaml'
    f.write_text(GOOD.replace('leg2_ankle', 'leg2_foot'))
    with pytest.raises(CalibrationError) as info:
        Calibration.load(f)
    assert str(info.value).startswith(f'{f}:{line_of(GOOD, "leg2_ankle")}: ')


def test_rounding_never_steps_past_a_limit(cal):
    for name in cal.names:
        j = cal.joint(name)
        for angle in (j.lower_rad, j.upper_rad, -5.0, 5.0):
            back = j.to_angle(j.to_pulse(angle))
            assert j.lower_rad <= back <= j.upper_rad, (name, angle, j.to_pulse(angle), back)
    flipped = cal.with_joint('leg1_knee', direction=-1, offset_us=0.4)
    j = flipped.joint('leg1_knee')
    for angle in np.linspace(-1, 1, 2001):
        assert j.lower_rad <= j.to_angle(j.to_pulse(angle)) <= j.upper_rad
    # inside the limits rounding is still to the nearest microsecond
    assert cal.to_pulse('leg1_knee', 0.7) == round(1470 + 286.48 * 0.7)


@pytest.mark.parametrize('mutate,line_needle,words', [
    (lambda t: t.replace('pwm_per_rad: 286.48', 'pwm_per_rad: 1.0e+308'), 'pwm_per_rad', 'us/rad in 100..2000'),
    (lambda t: t.replace('pwm_per_rad: 286.48', 'pwm_per_rad: 1.0e-300'), 'pwm_per_rad', 'us/rad in 100..2000'),
    (lambda t: t.replace('offset_us: 0}\n  leg1_knee', 'offset_us: 0, min_rad: -1.0e+308, max_rad: 1.0e+308}\n  leg1_knee'),
     'leg1_hip', 'min_rad -1e+308 is beyond the Table 1 limit -1.05 rad'),
    (lambda t: t.replace('offset_us: 0}\n  leg1_knee', 'offset_us: 0, min_rad: -3, max_rad: 3}\n  leg1_knee'),
     'leg1_hip', 'beyond the Table 1 limit'),
    (lambda t: t.replace('offset_us: 0}\n  leg1_knee', 'offset_us: 0, max_rad: 4.05}\n  leg1_knee'),
     'leg1_hip', 'max_rad 4.05 is beyond the Table 1 limit 1.05 rad'),
    (lambda t: t.replace('offset_us: 0}\n  leg1_knee', 'offset_us: 0, min_rad: 0.2, max_rad: 1.0}\n  leg1_knee'),
     'leg1_hip', 'the standing pose (0 rad) is outside min_rad..max_rad (0.2..1)'),
    (lambda t: t.replace('min_us: 1050, max_us: 1950, direction:  1, offset_us: 0}\n  leg1_knee',
                         'min_us: 1600, max_us: 1950, direction:  1, offset_us: 0}\n  leg1_knee'),
     'leg1_hip', 'centre_us 1500 is outside min_us..max_us'),
    (lambda t: t.replace('leg1_knee:   {channel:  1, centre_us: 1470, min_us: 1050, max_us: 1950',
                         'leg1_knee:   {channel:  1, centre_us: 1470, min_us: 1050, max_us: 1600'),
     'leg1_knee', 'the resting pose (0.6809 rad = 1665 us) is outside min_us..max_us (1050..1600)'),
])
def test_yaml_unsafe_values_are_refused_with_their_line(mutate, line_needle, words):
    text = mutate(GOOD)
    assert text != GOOD
    e = refused(text)
    assert words in str(e), str(e)
    assert e.line == line_of(text, line_needle), str(e)


def test_constructor_refuses_unsafe_values_too(cal):
    with pytest.raises(CalibrationError, match='beyond the Table 1 limit'):
        cal.with_joint('leg2_ankle', lower_rad=-3.0)
    with pytest.raises(CalibrationError, match='standing pose'):
        cal.with_joint('leg2_hip', lower_rad=0.1)
    with pytest.raises(CalibrationError, match='us/rad'):
        cal.with_joint('leg2_hip', pwm_per_rad=1e-300)
    assert cal.with_joint('leg2_hip', lower_rad=-0.5, upper_rad=0.5).to_pulse('leg2_hip', 1.0) == \
        math.floor(1470 + 286.48 * 0.5)


def _same(x: float, y: float) -> bool:
    """Equal bit for bit as floats (NaN with NaN, the sign of a zero)."""
    return (math.isnan(x) and math.isnan(y)) or (x == y and math.copysign(1.0, x) == math.copysign(1.0, y))


_angle = st.one_of(st.floats(-4.0, 4.0), st.sampled_from([0.0, -0.0, 0.785, -0.785, 1.5708, -1.5708, 1e-12]))


@settings(max_examples=60, deadline=None)
@given(trims=st.lists(st.tuples(st.integers(0, 17), st.floats(-40.0, 40.0), st.sampled_from([1, -1]),
                                st.floats(250.0, 330.0)), max_size=6),
       angles=st.lists(_angle, min_size=18, max_size=18),
       widths=st.lists(st.one_of(st.integers(0, 2600), st.just(65535)), min_size=18, max_size=18))
def test_the_pulse_table_is_eq_b1_joint_by_joint_bit_for_bit(trims, angles, widths):
    """PulseTable (the driver's Eq. B1 for a whole group) gives exactly what JointCalibration gives
    joint by joint: pulses and the inverse, for re-trimmed calibrations."""
    cal = Calibration.default()
    for i, offset, direction, slope in trims:
        try:
            cal = cal.with_joint(JOINT_NAMES[i], offset_us=offset, direction=direction, pwm_per_rad=slope)
        except CalibrationError:
            continue                        # a trim the calibration refuses: not a calibration to test
    joints = [cal.joint(n) for n in JOINT_NAMES]
    table = cal.table
    assert table.to_pulses(angles).tolist() == [j.to_pulse(a) for j, a in zip(joints, angles)]
    assert cal.pulses(angles).tolist() == [j.to_pulse(a) for j, a in zip(joints, angles)]
    ints = np.array(widths, dtype=np.int64)
    for got, j, w in zip(table.to_angles(ints).tolist(), joints, ints):
        assert _same(got, float(j.to_angle(w)))
    for got, j, w in zip(table.to_angles(ints.astype(float)).tolist(), joints, ints.astype(float)):
        assert _same(got, j.to_angle(w))


def test_the_pulse_table_refuses_a_non_finite_angle(cal):
    with pytest.raises(ValueError, match='finite'):
        cal.table.to_pulses([0.0] * 17 + [math.nan])
    with pytest.raises(ValueError, match='finite'):
        cal.pulses([math.inf] + [0.0] * 17)


def test_angles_from_widths_is_to_angle_of_each_joints_channel(cal):
    widths = np.random.default_rng(3).uniform(900.0, 2100.0, 32)
    widths[[0, 17]] = 0, 65535                    # off and held high: NaN
    q = cal.angles_from_widths(widths)
    for k, name in enumerate(JOINT_NAMES):
        assert _same(float(q[k]), cal.to_angle(name, widths[cal.channel(name)]))
