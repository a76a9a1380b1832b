"""SSC-32 command encoding (docs/ssc32.md §1, §2.3, §2.6)."""
import pytest

from tigerbug.ssc32 import protocol as p


def test_group_move_is_compact_with_t_at_the_end_and_cr():
    line = p.group_move({0: 1500, 10: 1470, 25: 1950}, time_ms=20)
    assert line == b'#0P1500#10P1470#25P1950T20\r'
    assert b'\n' not in line                       # LF does not end a command (§2.1)
    assert line.index(b'T') > line.rindex(b'#')    # a T before the first servo is lost (§2.3)


def test_group_move_without_time_and_with_speeds():
    assert p.group_move([(3, 1500)]) == b'#3P1500\r'
    assert p.group_move([(3, 1500)], time_ms=0) == b'#3P1500\r'
    assert p.group_move([(5, 1600), (17, 750)], time_ms=2000, speeds={17: 500}) == \
        b'#5P1600#17P750S500T2000\r'


@pytest.mark.parametrize('pulses,kw', [
    ({32: 1500}, {}), ({-1: 1500}, {}), ({0: 499}, {}), ({0: 2501}, {}), ({0: 1500.0}, {}),
    ({0: 1500}, {'time_ms': 65536}), ({0: 1500}, {'time_ms': -5}), ({0: 1500}, {'speeds': {0: 0}}),
    ({}, {}), ({c: 1500 for c in range(33)}, {}),
])
def test_group_move_refuses_what_the_board_would_misread(pulses, kw):
    if len(pulses) > 32:
        with pytest.raises(ValueError):          # 33 channels can't exist; 33 entries would wrap
            p.group_move([(c % 32, 1500) for c in range(33)])
        return
    with pytest.raises(ValueError):
        p.group_move(pulses, **kw)


def test_power_off_is_one_line_of_p0():
    assert p.power_off([0, 1, 10]) == b'#0P0#1P0#10P0\r'


def test_queries_and_replies():
    assert p.query_pulse_widths([0, 1, 17]) == b'QP0QP1QP17\r'
    assert p.decode_pulse_widths(b'\x96\x00\xff') == [1500, 0, 2550]
    assert p.QUERY_VERSION == b'VER\r' and p.QUERY_MOVING == b'Q\r'
    assert p.decode_version(b'SSC32-V2.03XE\r') == 'SSC32-V2.03XE'
    assert p.decode_version(b'\x13\xfeSS\r') is None and p.decode_version(b'') is None
    assert [b for b in range(256) if p.plausible_qp_byte(b)] == [0, *range(50, 251), 255]


def test_wire_arithmetic_matches_section_4():
    # 18 servos on the thesis pins (8 one-digit, 10 two-digit channels), 4-digit widths, T20:
    pins = [0, 1, 10, 17, 18, 19, 20, 21, 22, 23, 24, 25, 6, 7, 8, 3, 4, 5]
    line = p.group_move({c: 1500 for c in pins}, time_ms=20)
    assert len(line) == 8 * 7 + 10 * 8 + 4 == 140
    assert p.wire_time(len(line), 115200) == pytest.approx(12.15e-3, abs=0.01e-3)
    assert 1 / p.wire_time(len(line), 115200) == pytest.approx(82.3, abs=0.1)
    # an 18-byte QP reply: 0.6 ms + 18 * 86.8 us + 17 * 70 us = 3.35 ms (2.11)
    assert p.reply_time(18, 115200) == pytest.approx(3.35e-3, abs=0.02e-3)


def test_parse_group_move_inverts_group_move():
    line = p.group_move({0: 1500, 10: 1470}, time_ms=20)
    assert p.parse_group_move(line) == ({0: 1500, 10: 1470}, 20)
    assert p.parse_group_move(b'#3P1500\r') == ({3: 1500}, None)
