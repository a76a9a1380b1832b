"""The SSC-32 firmware model (tigerbug.ssc32.firmware) on an injected clock: no pty, no thread, the
time passed in. The board's behaviour is docs/ssc32.md §2 and §4.3-4.5; the emulator tests check
the same model through the pty in real time."""
import pytest

from tigerbug.ssc32.firmware import Ssc32Firmware, register_defaults
from tigerbug.ssc32.protocol import FRAME_S


def qp(fw: Ssc32Firmware, ch: int, t: float) -> int:
    fw.feed(f'QP{ch}\r'.encode(), t)
    (when, data), = fw.take_replies()
    assert when == t and len(data) == 1
    return data[0]


def q(fw: Ssc32Firmware, t: float) -> bytes:
    fw.feed(b'Q\r', t)
    return fw.take_replies()[0][1]


def test_a_timed_move_is_half_way_at_half_its_t():
    fw = Ssc32Firmware(start=0.0)
    fw.feed(b'#0P1500\r', 0.001)                       # off -> on: snaps, no frame needed
    assert fw.pulse_widths()[0] == 1500 and fw.ms_remaining == 1.0   # a group takes >= 1 ms
    fw.feed(b'#0P1000T1000\r', 0.101)                  # 500 us in 1000 ms: 10 us per 20 ms frame
    assert fw.target_widths()[0] == 1000 and fw.ms_remaining == 1000
    assert fw.advance(0.601) == 25                     # the frames at 0.12 .. 0.60 s
    assert fw.pulse_widths()[0] == pytest.approx(1250)
    assert q(fw, 0.601) == b'+' and qp(fw, 0, 0.601) == 125
    fw.advance(1.081)                                  # 24 more frames: 10 us short of the target
    assert fw.pulse_widths()[0] == pytest.approx(1010) and fw.moving()
    fw.advance(1.101)                                  # the 50th frame lands on it exactly
    assert fw.pulse_widths()[0] == 1000 and not fw.moving() and q(fw, 1.101) == b'.'


def test_a_group_arrives_together_after_the_slowest_servo():
    fw = Ssc32Firmware(start=0.0)
    fw.feed(b'#5P1500#17P2250#2P1500\r', 0.001)
    fw.feed(b'#5P1600#17P750S500#2P2250T2000\r', 0.011)
    assert fw.ms_remaining == 3000                     # max(T2000, 1500 us * 1000 / S500)
    start = {5: 1500, 17: 2250, 2: 1500}
    end = {5: 1600, 17: 750, 2: 2250}
    for k in range(1, 151):                            # 150 frames of 20 ms = 3 s
        fw.advance(k * FRAME_S + 0.001)
        w = fw.pulse_widths()
        done = [(w[c] - start[c]) / (end[c] - start[c]) for c in start]
        assert max(done) - min(done) < 1e-9            # the same progress on every servo
        assert done[0] == pytest.approx(k / 150)
    assert [fw.pulse_widths()[c] for c in start] == [1600, 750, 2250]
    assert not fw.moving()


def test_replies_carry_the_time_of_their_line():
    fw = Ssc32Firmware(variant='ssc32u', start=0.0)
    fw.feed(b'VER\r', 2.5)
    fw.feed(b'QP0 QP40 A\r', 2.6)                      # no byte for a channel >= 32
    fw.feed(b'RDFLT\r', 3.0)
    assert fw.take_replies() == [(2.5, b'SSC32-V2.50USB\r'), (2.6, b'\x00' + b'1'),
                                 (3.0 + fw.rdflt_delay_s, b'OK\r')]
    assert fw.take_replies() == []
    fw.feed(b'#0P1500', 3.1)                           # no CR yet: nothing runs
    assert fw.target_widths()[0] == 0
    fw.feed(b'\r', 3.2)
    assert fw.target_widths()[0] == 1500 and fw.take_replies() == []   # the board never echoes


def test_the_frames_before_a_line_run_before_it():
    fw = Ssc32Firmware(start=0.0)
    fw.feed(b'#0P2000\r', 0.001)
    fw.feed(b'#0P1000T200\r', 0.002)                   # 1000 us in 200 ms: 100 us per frame
    fw.feed(b'STOP 0\r', 0.101)                        # after the frames at 0.02 .. 0.10 s
    assert fw.pulse_widths()[0] == pytest.approx(1500) and fw.target_widths()[0] == pytest.approx(1500)
    fw.advance(1.0)
    assert fw.pulse_widths()[0] == pytest.approx(1500)


def test_a_stalled_clock_does_not_replay_every_missed_frame():
    fw = Ssc32Firmware(start=0.0)
    assert fw.advance(3600.0) == 501                   # an hour late: the catch-up is cut short
    assert fw.next_frame == pytest.approx(3600.0 + FRAME_S)


def test_reset_drops_the_outputs_the_move_and_the_parser_but_not_the_registers():
    fw = Ssc32Firmware(start=0.0)
    fw.feed(b'R4=960\r#0P1500\r#0P1000T1000\r#1P', 0.001)
    fw.feed(b'Q\r', 0.002)
    fw.reset()
    assert (fw.pulse_widths() == 0).all() and (fw.target_widths() == 0).all() and not fw.moving()
    assert fw.take_replies() == []
    fw.feed(b'1500\r', 0.003)                          # the half line before the reset is gone
    assert fw.target_widths()[1] == 0
    assert fw.registers[4] == 960 and register_defaults(115200)[4] == 11520
