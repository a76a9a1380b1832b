"""The driver's serial thread (tigerbug.ssc32.driver) against the emulator on a real pty, no ROS."""
import time

import numpy as np
import pytest

from tigerbug.kinematics import inverse_kinematics
from tigerbug.model import JOINT_NAMES
from tigerbug.ssc32 import protocol as p
from tigerbug.ssc32.calibration import Calibration
from tigerbug.ssc32.driver import DriverConfig, Ssc32Driver
from tigerbug.ssc32.emulator import Ssc32Emulator
from tigerbug.workspace import resting_feet

CAL = Calibration.default()
ZERO = [0.0] * 18
RESTING = inverse_kinematics(resting_feet(0.04)).angles


class Rig:
    """An emulator at a symlink and a driver on it; collects what the driver reports."""

    def __init__(self, link, **config):
        self.link = link
        self.emu = Ssc32Emulator(link_path=link).start()
        self.events = []
        self.commands = []
        self.readbacks = []
        cfg = dict(port=link, readback_hz=0.0, reconnect_max_s=0.5)
        cfg.update(config)
        self.driver = Ssc32Driver(CAL, DriverConfig(**cfg), on_command=lambda n, a: self.commands.append((n, a)),
                                  on_readback=lambda n, a: self.readbacks.append(a),
                                  on_event=lambda lvl, m: self.events.append((lvl, m)))
        self.driver.start()

    def moves(self, since=0):
        """The group-move lines (not queries) that arrived at the board, parsed."""
        return [p.parse_group_move(line) for _, line in self.emu.lines(since) if line.startswith(b'#')]

    def wait_moves(self, n, since=0, timeout=5.0):
        assert self.emu.wait_for(lambda e: len(self.moves(since)) >= n, timeout), \
            (self.emu.lines(since), self.events)
        return self.moves(since)

    def wait_status(self, key, value, timeout=5.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.driver.status()[key] == value:
                return
            time.sleep(0.02)
        raise AssertionError(f'{key} never became {value!r}: {self.driver.status()} {self.events}')

    def close(self):
        self.driver.stop('hold')
        self.emu.stop()


@pytest.fixture
def rig(tmp_path):
    r = Rig(str(tmp_path / 'ssc32'))
    r.wait_status('link', 'connected')
    yield r
    r.close()


def pulses_of(names, angles):
    return {CAL.channel(n): CAL.to_pulse(n, a) for n, a in zip(names, angles)}


def test_connect_sequence_first_move_without_t_then_only_changes(rig):
    assert rig.emu.received.startswith(b'\x1b\rVER\r')     # ssc32.md §3.1
    assert rig.driver.status()['version'] == 'SSC32-V2.03XE'
    assert rig.driver.set_targets(JOINT_NAMES, ZERO) is None
    (first, t), = rig.wait_moves(1)
    assert t is None and first == pulses_of(JOINT_NAMES, ZERO)       # all 18, no S/T
    assert list(first) == sorted(first)                               # ascending channels
    assert rig.driver.set_targets(['leg3_knee', 'leg1_hip'], [0.4, -0.2]) is None
    moves = rig.wait_moves(2)
    # only what changed; T: the knee's 115 us at the 9.52 rad/s cap (2727 us/s) take 42.2 ms > T20
    assert moves[1] == ({21: 1475 + 115, 0: 1500 - 57}, 43)
    assert (rig.emu.target_widths()[[0, 21]] == [1443, 1590]).all()
    # the same targets again: nothing to send, but the commanded state is still reported
    n = len(rig.commands)
    rig.driver.set_targets(['leg1_hip'], [-0.2])
    assert rig.emu.wait_for(lambda e: len(rig.commands) > n, 2)
    time.sleep(0.1)
    assert len(rig.moves()) == 2
    names, angles = rig.commands[-1]
    assert sorted(names) == sorted(JOINT_NAMES)
    assert angles[names.index('leg1_hip')] == pytest.approx(-57 / 286.48)


def test_bad_targets_send_nothing(rig):
    bad = [(['leg1_hip'], [float('nan')]), (['leg1_hip', 'leg1_knee'], [0.1]),
           (['leg9_hip'], [0.1]), (['leg1_hip'], [float('inf')]), (['leg1_hip', 'leg1_hip'], [0.1, 0.2])]
    for names, pos in bad:
        assert rig.driver.set_targets(names, pos) is not None
    time.sleep(0.2)
    assert rig.moves() == [] and rig.driver.status()['rejected_messages'] == len(bad)
    rig.driver.set_targets(['leg2_ankle'], [0.1])
    assert rig.wait_moves(1) == [({19: 1529}, None)]


def test_newly_powered_servos_go_in_their_own_line_without_t(rig):
    rig.driver.set_targets(['leg1_hip'], [0.0])
    rig.wait_moves(1)
    rig.driver.set_targets(['leg1_hip', 'leg4_ankle'], [0.1, 0.1])
    moves = rig.wait_moves(3)
    assert moves[1:] == [({25: 1529}, None), ({0: 1529}, 20)]


def test_newest_target_wins_and_nothing_queues(rig):
    """Targets far faster than the line: the driver drops the stale ones, never queues them."""
    rig.driver.set_targets(JOINT_NAMES, ZERO)
    rig.wait_moves(1)
    n0 = rig.emu.line_count
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < 1.0:
        k += 1
        rig.driver.set_targets(JOINT_NAMES, [0.001 * (k % 300)] * 18)
        time.sleep(0.0005)
    final = [0.001 * (k % 300)] * 18
    want = CAL.pulses(final)
    assert rig.emu.wait_for(lambda e: all(e.target_widths()[list(CAL.channels)] == want), 2)
    lag = time.monotonic() - t0 - 1.0
    sent = len(rig.moves(n0))
    line_rate = 1 / p.wire_time(140, 115200)                          # ~82 groups/s
    assert k > 3 * sent                                                # most targets were dropped
    assert sent <= (1.0 + lag) * line_rate * 1.1 + 2                  # never more than the line carries
    assert lag < 0.5                                                   # the last target was not stuck behind old ones


def test_max_rate_caps_the_group_rate(tmp_path):
    r = Rig(str(tmp_path / 'ssc32'), max_rate_hz=20.0)
    try:
        r.wait_status('link', 'connected')
        n0 = r.emu.line_count
        t0 = time.monotonic()
        k = 0
        while time.monotonic() - t0 < 1.0:
            k += 1
            r.driver.set_targets(['leg1_hip'], [0.001 * k])
            time.sleep(0.002)
        sent = len(r.moves(n0))
        assert 10 <= sent <= 23
    finally:
        r.close()


def test_relax_lasts_until_enable(rig):
    rest = RESTING.ravel().tolist()
    rig.driver.set_targets(JOINT_NAMES, rest)                # lying down: nothing to sit
    rig.wait_moves(1)
    assert rig.driver.power_state == 'powered'
    assert rig.driver.relax() == (True, 'powered down 18 servos')
    moves = rig.wait_moves(2)
    assert moves[1] == ({ch: 0 for ch in sorted(CAL.channels)}, None)
    assert rig.emu.wait_for(lambda e: not e.pulse_widths().any(), 1)
    assert rig.driver.power_state == 'relaxed'
    # targets keep coming (a controller at 50 Hz): the servos stay off
    for k in range(10):
        rig.driver.set_targets(JOINT_NAMES, [0.01 * k] * 18)
        time.sleep(0.02)
    time.sleep(0.1)
    assert len(rig.moves()) == 2 and not rig.emu.pulse_widths().any()
    rig.driver.set_targets(JOINT_NAMES, rest)
    assert rig.driver.enable() == (True, 'powered: the next target drives the servos')
    assert rig.driver.power_state == 'powered'
    assert rig.wait_moves(3)[2] == (pulses_of(JOINT_NAMES, rest), None)   # the newest, first move: no T
    assert rig.driver.enable() == (True, 'already powered')


def test_relax_and_on_exit_relax_sit_down_first(rig):
    rig.driver.set_targets(JOINT_NAMES, ZERO)                # standing: feet 106 mm below the body
    rig.wait_moves(1)
    t0 = time.monotonic()
    ok, message = rig.driver.relax()
    assert ok and message == 'sat down and powered down 18 servos'
    assert time.monotonic() - t0 >= 1.4                      # sit_time_s 1.5
    assert rig.emu.wait_for(lambda e: not e.pulse_widths().any(), 2)   # read in its own thread
    moves = rig.moves()
    assert moves[-1] == ({ch: 0 for ch in sorted(CAL.channels)}, None)
    sit = moves[1:-1]
    assert len(sit) > 30 and all(t is not None for _, t in sit)        # speed-capped, in frames
    last = {**moves[0][0]}
    for group, _ in sit:
        last.update(group)
    want = pulses_of(JOINT_NAMES, RESTING.ravel())
    assert all(abs(last[ch] - pw) <= 1 for ch, pw in want.items())     # down at the resting pose
    # on_exit relax: sit down too, then power off
    rig.driver.enable()
    rig.driver.set_targets(JOINT_NAMES, ZERO)
    rig.wait_moves(len(moves) + 1)
    n = rig.emu.line_count
    rig.driver.stop('relax')
    assert rig.emu.wait_for(lambda e: e.line_count > n + 30, 2)
    assert rig.emu.wait_for(lambda e: not e.pulse_widths().any(), 2)
    assert rig.moves(n)[-1] == ({ch: 0 for ch in sorted(CAL.channels)}, None)


def test_every_move_is_speed_capped_from_the_board_pulse(rig):
    """Whatever is asked (a 0.68 rad knee jump, then a reversal mid-move), no servo's pulse on
    the board moves faster than max_joint_speed: T is from where the interpolation is."""
    rig.driver.set_targets(JOINT_NAMES, ZERO)
    rig.wait_moves(1)
    cap = 9.5208 * 286.48                                       # us/s
    rig.driver.set_targets(['leg1_knee'], [0.68])                # 195 us: 71.5 ms at the cap
    (group, t), = rig.wait_moves(2)[1:]
    assert group == {1: 1470 + 195} and t == 72
    time.sleep(0.03)                                            # about 40% there: reverse
    rig.driver.set_targets(['leg1_knee'], [-0.68])
    (group, t), = rig.wait_moves(3)[2:]
    moved = 0.3 * 195                                           # at least this far at the reversal
    assert group == {1: 1470 - 195} and t >= (195 + moved) / cap * 1000
    # sampled on the board, the pulse never moves faster than the cap
    samples = []
    deadline = time.monotonic() + 0.4
    while time.monotonic() < deadline:
        samples.append((time.monotonic(), rig.emu.pulse_widths()[1]))
        time.sleep(0.005)
    for (ta, pa), (tb, pb) in zip(samples, samples[5:]):
        # the board steps once per 20 ms frame: one frame's step of slack
        assert abs(pb - pa) <= cap * (tb - ta + 0.02) * 1.05 + 2, (ta, pa, tb, pb)
    assert rig.driver.status()['speed_capped_groups'] >= 2


def test_hold_on_exit_sends_nothing(rig):
    rig.driver.set_targets(JOINT_NAMES, ZERO)
    rig.wait_moves(1)
    n = rig.emu.line_count
    rig.driver.stop('hold')
    time.sleep(0.1)
    assert rig.emu.lines(n) == [] and rig.emu.pulse_widths().any()


def test_board_reset_is_detected_and_the_pose_resent(tmp_path):
    r = Rig(str(tmp_path / 'ssc32'), readback_hz=10.0)
    try:
        r.wait_status('link', 'connected')
        r.driver.set_targets(JOINT_NAMES, [0.1] * 18)
        r.wait_moves(1)
        assert r.emu.wait_for(lambda e: len(r.readbacks) >= 2, 3)
        assert np.allclose(r.readbacks[-1], 0.1, atol=0.02)            # 10 us steps of QP
        r.driver.set_targets(['leg1_knee'], [0.2])
        r.wait_moves(2)
        r.emu.brownout()
        moves = r.wait_moves(3)
        assert moves[2] == (pulses_of(JOINT_NAMES, [0.1, 0.2] + [0.1] * 16), None)   # full pose, no T
        assert r.driver.status()['board_resets'] == 1
        assert any('board reset' in m for _, m in r.events)
    finally:
        r.close()


def test_missing_port_then_it_appears(tmp_path):
    link = str(tmp_path / 'ssc32')
    events = []
    d = Ssc32Driver(CAL, DriverConfig(port=link, readback_hz=0, reconnect_max_s=0.4),
                    on_event=lambda lvl, m: events.append((lvl, m)))
    d.start()
    try:
        d.set_targets(JOINT_NAMES, ZERO)                   # arrives while there is no board
        time.sleep(0.5)
        s = d.status()
        assert s['link'] != 'connected' and 'No such file' in s['last_error']
        assert s['errors'] >= 2                            # it keeps trying
        with Ssc32Emulator(link_path=link) as emu:
            assert emu.wait_for(lambda e: any(line.startswith(b'#') for _, line in e.lines()), 3)
            line = next(line for _, line in emu.lines() if line.startswith(b'#'))
            assert p.parse_group_move(line) == (pulses_of(JOINT_NAMES, ZERO), None)
            assert d.status()['link'] == 'connected'
    finally:
        d.stop()


def test_port_vanishes_and_comes_back_at_the_same_path(rig):
    rig.driver.set_targets(JOINT_NAMES, ZERO)
    rig.wait_moves(1)
    rig.emu.stop()
    rig.wait_status('link', 'disconnected', 3)
    rig.driver.set_targets(['leg1_hip'], [0.3])                        # while unplugged
    rig.emu = emu2 = Ssc32Emulator(link_path=rig.link).start()    # rig.close() stops it
    rig.wait_status('link', 'connected', 5)
    (pose, t), = rig.wait_moves(1)
    assert t is None and pose == pulses_of(JOINT_NAMES, [0.3] + ZERO[1:])   # the newest pose, no T
    assert emu2.received.startswith(b'\x1b\rVER\r')
    rig.driver.set_targets(['leg1_hip'], [0.0])
    assert rig.wait_moves(2)[1] == ({0: 1500}, 32)            # 86 us at 2727 us/s: 31.5 ms
    assert rig.driver.status()['connects'] == 2


def test_garbage_ver_and_garbage_readback(tmp_path):
    link = str(tmp_path / 'ssc32')
    with Ssc32Emulator(link_path=link, seed=3) as emu:
        emu.garble_tx(1.0)
        d = Ssc32Driver(CAL, DriverConfig(port=link, readback_hz=20, reconnect_max_s=0.3))
        d.start()
        try:
            d.set_targets(JOINT_NAMES, ZERO)
            time.sleep(0.8)
            s = d.status()
            assert s['link'] != 'connected' and 'VER' in s['last_error'] and s['groups_sent'] == 0
            assert not any(line.startswith(b'#') for _, line in emu.lines())
            emu.garble_tx(0.0)
            assert emu.wait_for(lambda e: e.pulse_widths().any(), 3)
            assert d.status()['link'] == 'connected'
            emu.garble_tx(1.0)                                # now the QP replies turn to noise
            deadline = time.monotonic() + 3
            while time.monotonic() < deadline and d.status()['link'] == 'connected':
                time.sleep(0.02)
            s = d.status()
            assert s['link'] != 'connected'
            assert 'QP read-back' in s['last_error'] or 'VER' in s['last_error'], s
            assert s['board_resets'] == 0                     # noise is not mistaken for a reset
            emu.garble_tx(0.0)
            deadline = time.monotonic() + 3
            while time.monotonic() < deadline and d.status()['link'] != 'connected':
                time.sleep(0.02)
            assert d.status()['link'] == 'connected'
        finally:
            d.stop()


def test_write_timeout_recovers(tmp_path):
    link = str(tmp_path / 'ssc32')
    events = []
    with Ssc32Emulator(link_path=link, baud=1_000_000) as emu:
        d = Ssc32Driver(CAL, DriverConfig(port=link, baud=1_000_000, readback_hz=0, write_timeout_s=0.2,
                                          reconnect_max_s=0.3), on_event=lambda lvl, m: events.append(m))
        d.start()
        try:
            deadline = time.monotonic() + 3
            while d.status()['link'] != 'connected' and time.monotonic() < deadline:
                time.sleep(0.02)
            emu.pause_rx(True)                                 # the board stops taking bytes
            k = 0
            deadline = time.monotonic() + 10
            while not any('write timeout' in m for m in events) and time.monotonic() < deadline:
                k += 1
                d.set_targets(JOINT_NAMES, [0.001 * (k % 500)] * 18)
                time.sleep(0.001)
            assert any('write timeout' in m for m in events), (d.status(), events)
            time.sleep(0.1)
            assert d.status()['link'] != 'connected'     # no VER answer while the board is stuck
            emu.pause_rx(False)
            d.set_targets(JOINT_NAMES, [-0.25] * 18)          # not among the flood's values
            want = CAL.pulses([-0.25] * 18)
            assert emu.wait_for(lambda e: all(e.target_widths()[list(CAL.channels)] == want), 5)
            assert d.status()['link'] == 'connected', (d.status(), events)
        finally:
            d.stop()
