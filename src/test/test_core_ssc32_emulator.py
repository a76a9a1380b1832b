"""The SSC-32 emulator against the board's behaviour in docs/ssc32.md (§2, §4), through pyserial on its pty."""
import os
import time

import pytest
import serial

from tigerbug.ssc32 import protocol as p
from tigerbug.ssc32.emulator import Ssc32Emulator


class Board:
    """A pyserial port on the emulator, with helpers that read fixed-size raw replies."""

    def __init__(self, emu, baud=115200):
        self.emu = emu
        self.ser = serial.Serial(emu.port, baud, timeout=1.0)

    def send(self, data: bytes, settle_frames: int = 0):
        n = self.emu.line_count
        self.ser.write(data)
        if data.endswith(b'\r'):
            assert self.emu.wait_for(lambda e: e.line_count > n, 3), 'the line never arrived'
        if settle_frames:
            time.sleep(settle_frames * p.FRAME_S + 0.01)

    def ask(self, data: bytes, n: int) -> bytes:
        self.ser.reset_input_buffer()
        self.ser.write(data)
        return self.ser.read(n)

    def silent(self, data: bytes) -> bytes:
        """Send and return whatever comes back within 0.15 s (the board should stay silent)."""
        self.ser.reset_input_buffer()
        self.send(data)
        self.ser.timeout = 0.15
        try:
            return self.ser.read(64)
        finally:
            self.ser.timeout = 1.0

    def qp(self, ch: int) -> int:
        r = self.ask(f'QP{ch}\r'.encode(), 1)
        assert len(r) == 1
        return r[0]

    def q(self) -> bytes:
        return self.ask(b'Q\r', 1)

    def wait_done(self, timeout: float) -> float:
        t0 = time.monotonic()
        assert self.emu.wait_for(lambda e: not e.moving(), timeout)
        return time.monotonic() - t0


@pytest.fixture
def emu(tmp_path):
    with Ssc32Emulator(link_path=str(tmp_path / 'ssc32')) as e:
        yield e


@pytest.fixture
def board(emu):
    b = Board(emu)
    yield b
    b.ser.close()


def test_ver_per_variant(tmp_path):
    for variant, version in (('ssc32u', b'SSC32-V2.50USB\r'), ('ssc32', b'SSC32-V2.03XE\r')):
        with Ssc32Emulator(variant=variant) as e:
            assert Board(e).ask(b'VER\r', len(version)) == version
    with Ssc32Emulator(version='SSC32-TEST') as e:
        assert Board(e).ask(b'ver\r', 11) == b'SSC32-TEST\r'      # names are not case sensitive


def test_cold_board(board):
    assert board.qp(0) == 0
    assert board.q() == b'.'


def test_first_move_snaps_but_t_keeps_q_busy(board, emu):
    board.send(b'#0P1500\r', settle_frames=1)
    assert board.qp(0) == 150
    board.send(b'#1P1500T2000\r', settle_frames=1)        # first command of channel 1: snaps
    assert board.qp(1) == 150 and board.q() == b'+'
    assert 1800 <= emu.ms_remaining() <= 2000
    elapsed = board.wait_done(5)
    assert 1.7 <= elapsed <= 3.0
    assert board.q() == b'.'


def test_timed_move_is_linear(board, emu):
    board.send(b'#0P1500\r', settle_frames=2)
    t0 = time.monotonic()
    board.send(b'#0P1000T1000\r')
    assert board.q() == b'+'
    time.sleep(0.5 - (time.monotonic() - t0))
    mid = board.qp(0)
    assert 115 <= mid <= 135, mid                          # about 125 at 0.5 s
    assert board.q() == b'+'
    board.wait_done(3)
    total = time.monotonic() - t0
    assert 0.9 <= total <= 2.0, total
    assert board.qp(0) == 100 and board.q() == b'.'


def test_guide_group_example_all_arrive_together(board, emu):
    board.send(b'#5P1500#17P2250#2P1500\r', settle_frames=2)
    board.send(b'#5P1600#17P750S500#2P2250T2000\r')
    # duration = max(T2000, |750 - 2250| * 1000 / 500) = 3000 ms
    assert 2900 <= emu.ms_remaining() <= 3000
    start = {5: 1500, 17: 2250, 2: 1500}
    end = {5: 1600, 17: 750, 2: 2250}
    time.sleep(0.8)
    w = emu.pulse_widths()
    fractions = [(w[c] - start[c]) / (end[c] - start[c]) for c in start]
    assert 0.1 < fractions[0] < 0.9
    assert max(fractions) - min(fractions) < 0.02, fractions   # same progress on every servo
    assert emu.wait_for(lambda e: e.pulse_widths()[17] == 750, 5)
    w = emu.pulse_widths()
    assert w[5] == 1600 and w[2] == 2250                   # the same frame brought all three home
    assert board.wait_done(1) < 0.2


def test_last_command_type_wins(board, emu):
    board.send(b'#0P1000\r', settle_frames=2)
    assert board.ask(b'#0P1500 QP0\r', 1) == bytes([100])  # the query runs, the move does not
    assert emu.target_widths()[0] == 1000
    assert board.silent(b'QP0 #0P1500\r') == b''           # the move runs, no reply
    assert emu.target_widths()[0] == 1500


def test_escape_cancels_the_line(board, emu):
    board.send(b'#0P1200\r', settle_frames=2)
    assert board.silent(b'#0P1500\x1b\r') == b''
    time.sleep(0.05)
    assert emu.target_widths()[0] == 1200 and board.qp(0) == 120


def test_pulse_range_off_and_bad_channel(board, emu):
    board.send(b'#0P3000\r', settle_frames=2)
    assert board.qp(0) == 250
    board.send(b'#0P100\r', settle_frames=2)
    assert board.qp(0) == 50
    board.send(b'#0P0\r', settle_frames=2)
    assert board.qp(0) == 0 and emu.pulse_widths()[0] == 0
    before = emu.target_widths()
    board.send(b'#40P1500\r', settle_frames=1)
    assert (emu.target_widths() == before).all()


def test_query_replies_are_raw_bytes(board, emu):
    assert len(board.ask(b'VA VB\r', 2)) == 2
    assert board.ask(b'A B C D\r', 4) == b'1111'
    assert len(board.ask(b'QP0QP1QP2\r', 3)) == 3
    assert board.ask(b'QP0QP40QP1\r', 3) == b'\x00\x00'   # no byte for a channel >= 32
    emu.set_digital_input('B', False)
    emu.set_digital_input('B', True)
    assert board.ask(b'A B BL BL\r', 4) == b'1101'          # the latch saw B low once


def test_h_and_l_need_a_space(board, emu):
    board.send(b'#3 H #4 L\r', settle_frames=1)
    assert board.ask(b'QP3QP4\r', 2) == bytes([255, 0])
    board.send(b'#3P1500#4P1500\r', settle_frames=1)
    board.send(b'#3H#4L\r', settle_frames=1)                # 'H#' is one unknown name
    assert board.ask(b'QP3QP4\r', 2) == bytes([0, 150])     # ch3 off (!), ch4 unchanged


def test_t_before_the_servos_is_lost(board, emu):
    board.send(b'#0P1000\r', settle_frames=2)
    board.send(b'T500 #0P2000\r')
    assert emu.ms_remaining() < 40                          # instant (65535 us/s default speed)
    board.send(b'#0P1000\r', settle_frames=3)
    board.send(b'#0P2000 T500\r')
    assert 440 <= emu.ms_remaining() <= 500
    assert board.q() == b'+'


def test_s0_is_a_65_second_move(board, emu):
    board.send(b'#0P1000\r', settle_frames=2)
    board.send(b'#0P1500 S0\r', settle_frames=3)
    assert emu.ms_remaining() >= 65535 - 200
    assert board.qp(0) == 100                               # 0.15 us per frame: still at 1000


def test_parser_details(board, emu):
    assert board.silent(b'#0P1200\r') == b''                # the board never echoes
    board.send(b'#0P1300\n', settle_frames=2)               # LF does not end a command
    assert emu.target_widths()[0] == 1200
    board.send(b'\r', settle_frames=2)                      # ... the CR does
    assert emu.target_widths()[0] == 1300
    board.send(b'#0p1400\r')                                # lower case
    assert emu.target_widths()[0] == 1400
    board.send(b'#0P1600.0\r')                              # a float: the .0 is dropped
    assert emu.target_widths()[0] == 1600
    board.send(b'#0P99999\r')                               # saturates at 65535 = held high
    assert emu.target_widths()[0] == 65535
    # 33 entries: the 33rd overwrites the first, so channel 0 never gets its command, and the
    # 33rd (#1P2000, now entry 1) runs before the second (#1P1000, entry 2)
    board.send(b'#0P0\r', settle_frames=2)
    board.send(b''.join(b'#%dP1000' % c for c in range(32)) + b'#1P2000\r', settle_frames=2)
    w = emu.target_widths()
    assert w[0] == 0 and w[1] == 1000 and w[31] == 1000


def test_offsets_stop_bank_registers_minissc(board, emu):
    board.send(b'#0PO50\r')
    board.send(b'#0P1500\r', settle_frames=2)
    assert emu.pulse_widths()[0] == 1550 and board.qp(0) == 155
    board.send(b'#0PO0\r#1P1000\r', settle_frames=2)
    board.send(b'#1P2000T1000\r', settle_frames=10)
    board.send(b'STOP 1\r', settle_frames=3)
    w = emu.pulse_widths()[1]
    assert 1100 < w < 1900 and emu.target_widths()[1] == w
    board.send(b'#1:255\r', settle_frames=1)                # bank 1 = channels 8..15 high
    assert all(emu.pulse_widths()[8:16] == 65535)
    assert board.ask(b'R4\r', 6) == b'11520\r'
    assert board.silent(b'R4=960\r') == b''
    assert board.ask(b'R4\r', 4) == b'960\r'
    board.send(b'\xff\x02\x7d')                             # Mini-SSC II: ch 2, pos 125 -> 1500
    time.sleep(0.05)
    assert emu.pulse_widths()[2] == 1500


def test_reply_takes_the_time_of_the_line(board, emu):
    cmd = p.query_pulse_widths(range(18))
    t0 = time.monotonic()
    r = board.ask(cmd, 18)
    took = time.monotonic() - t0
    assert len(r) == 18
    assert took >= p.wire_time(len(cmd), 115200) + p.reply_time(18, 115200) - 0.5e-3


def test_brownout_and_faults(board, emu):
    board.send(b'#0P1500#1P1500\r', settle_frames=1)
    emu.brownout()
    assert board.silent(b'') == b''                         # nothing sent on reset
    assert board.ask(b'QP0QP1\r', 2) == b'\x00\x00'
    emu.garble_tx(1.0)
    assert board.ask(b'VER\r', 14) != b'SSC32-V2.03XE\r'
    emu.garble_tx(0.0)
    emu.drop_rx(1.0)
    board.ser.write(b'#0P1500\r')
    time.sleep(0.1)
    assert emu.target_widths()[0] == 0 and emu.rx_dropped == 8
    emu.drop_rx(0.0)


def test_reopen_the_port_and_stop_removes_the_link(tmp_path):
    link = tmp_path / 'ssc32'
    emu = Ssc32Emulator(link_path=str(link)).start()
    assert os.path.realpath(link).startswith('/dev/pts/')
    Board(emu).send(b'#0P1500\r')
    b = Board(emu)                                           # closed and opened again
    assert b.ask(b'QP0\r', 1) == bytes([150])
    assert emu.received.startswith(b'#0P1500\r')
    assert emu.lines()[-1][1] == b'QP0\r'
    emu.stop()
    assert not os.path.lexists(link)
    with pytest.raises(serial.SerialException):
        b.ser.write(b'Q\r')


def test_wrong_baud_gives_garbage_when_enforced():
    with Ssc32Emulator(enforce_baud=True, seed=1) as e:
        slow = Board(e, baud=9600)
        slow.ser.timeout = 0.2
        assert slow.ask(b'VER\r', 14) != b'SSC32-V2.03XE\r'
        slow.ser.close()
        right = Board(e, baud=115200)
        right.send(b'\x1b\r')           # drop the half line the noise left in the parser
        assert right.ask(b'VER\r', 14) == b'SSC32-V2.03XE\r'
