"""The SSC-32's firmware as a pure model: bytes in, servo pulses and replies out (docs/ssc32.md §4.3-4.6).

    fw = Ssc32Firmware(start=0.0)
    fw.feed(b'#0P1500\\r', t=0.0)                 # bytes that have arrived at time t (seconds)
    fw.feed(b'#0P1000T1000\\r', t=0.1)
    fw.advance(0.6)                              # run the 20 ms frames due up to t = 0.6 s
    fw.pulse_widths()[0]                         # about 1250 us: half way through the 1 s move
    fw.take_replies()                            # [(time the reply is ready, bytes), ...]

No I/O, no threads, no clock of its own: the caller passes the time in (the transport in
``emulator.py`` passes ``time.monotonic()``, the tests any clock they like). What it models, as
docs/ssc32.md §2 describes the board:
- a byte-stream parser without line buffer (§4.3): CR executes, ESC cancels, LF/space ignored,
  unknown names ignored silently, numbers saturate at 65535, the last command type in a line wins,
  a T before the first servo is lost, at most 32 entries per group (the 33rd overwrites the first);
- a 20 ms frame clock (§4.4): each servo moves linearly to its target so that all servos of a group
  arrive together after max(T, |delta|*1000/S) ms (§2.3); the first command of an off servo snaps;
- replies (Q, QP, A..D, VA..VD raw bytes; VER and register reads end with CR), handed out with the
  time their line executed; the wire timing of the reply (§1) is the transport's.
"""
from __future__ import annotations

import math

import numpy as np

from .protocol import CHANNELS, FRAME_S, PULSE_HIGH, PULSE_MAX_US, PULSE_MIN_US

CR, ESC, LF, SP, TAB = 0x0D, 0x1B, 0x0A, 0x20, 0x09

# Command names that take a number, and those that do not (ssc32.md §4.3). Anything else is
# ignored silently, as the firmware does.
_NUMBER_COMMANDS = {'#', 'P', 'S', 'T', 'PO', 'QP', 'STOP', 'R', '=', ':'}
_PLAIN_COMMANDS = {'H', 'L', 'Q', 'VER', 'RDFLT', 'XQ'}

NONE, PULSE, OFFSET, QUERY, BANK, STOP, REG = range(7)

VERSIONS = {'ssc32': 'SSC32-V2.03XE', 'ssc32u': 'SSC32-V2.50USB'}
INPUTS = {'ssc32': 'ABCD', 'ssc32u': 'ABCDEF'}
ANALOG = {'ssc32': 'ABCD', 'ssc32u': 'ABCDEFGH'}

# A caller that did not advance the clock for this many frames (a stopped process) resumes the
# frame clock from its time instead of running every missed frame.
_MAX_CATCH_UP_FRAMES = 500


def _name_char(c: int) -> bool:
    """Command name characters: '!'..'}' except digits and + - . (ssc32.md §2.1)."""
    return 0x21 <= c <= 0x7D and not (0x30 <= c <= 0x39) and c not in (0x2B, 0x2D, 0x2E)


def register_defaults(baud: int) -> dict[int, int]:
    """The board's registers after RDFLT (ssc32.md §2.7)."""
    regs = {0: 0, 1: 600, 2: 70, 3: 0, 4: baud // 10}
    for ch in range(32):
        regs[32 + ch] = 0            # pulse offsets
        regs[64 + ch] = 1500         # initial pulse widths
        regs[96 + ch] = 500          # minimum widths
        regs[128 + ch] = 2500        # maximum widths
        regs[160 + ch] = 65535       # maximum speeds
    return regs


class Ssc32Firmware:
    """One SSC-32 board's firmware state. Not thread-safe: its owner serialises the calls."""

    def __init__(self, *, baud: int = 115200, variant: str = 'ssc32', version: str | None = None,
                 qp_includes_offset: bool = True, extended_range: bool = True,
                 mini_ssc: bool = True, rdflt_delay_s: float = 1.2, start: float = 0.0):
        if variant not in VERSIONS:
            raise ValueError(f"variant must be one of {', '.join(VERSIONS)}, got {variant!r}")
        self.baud = int(baud)
        self.variant = variant
        self.version = version if version is not None else VERSIONS[variant]
        self.qp_includes_offset = qp_includes_offset
        self.mini_ssc = mini_ssc
        self.rdflt_delay_s = rdflt_delay_s
        self.pulse_min, self.pulse_max = (PULSE_MIN_US, PULSE_MAX_US) if extended_range else (750, 2250)
        self.next_frame = start + FRAME_S
        self.din = {k: True for k in INPUTS[variant]}       # pulled up: '1'
        self.latched = {k: False for k in INPUTS[variant]}
        self.vin = {k: 0 for k in ANALOG[variant]}
        self.registers = register_defaults(self.baud)
        self._replies: list[tuple[float, bytes]] = []
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """The board after power-up or a reset: every output off, no move, empty parser, no reply
        pending (§2.8). The inputs and registers stay."""
        self._target = np.zeros(CHANNELS)
        self._current = np.zeros(CHANNELS)
        self._step = np.zeros(CHANNELS)
        self._offset = np.zeros(CHANNELS)
        self.ms_remaining = 0.0
        self._replies.clear()
        self._reset_parser()
        self._clear_group()

    def _reset_parser(self) -> None:
        self._state = 'wait'
        self._name = bytearray()
        self._num_cmd = ''
        self._num_val = 0
        self._num_sign = 1
        self._num_digits = False
        self._num_started = False
        self._mini_ch = 0

    def _clear_group(self) -> None:
        self._type = NONE
        self._entries: list[list] = []       # [channel, target, speed] (speed None = 65535)
        self._entry_count = 0
        self._group_time = 0
        self._chan: int | None = None
        self._hash = 0
        self._query = bytearray()
        self._pending_offsets: np.ndarray | None = None   # the offsets of an OFFSET group
        self._stops: list[int] = []
        self._banks: list[tuple[int, int]] = []
        self._regops: list[list] = []

    # ------------------------------------------------------------------ the owner's view
    def pulse_widths(self) -> np.ndarray:
        """(32,) current (interpolated) output width per channel in us; 0 = off, 65535 = high."""
        return self._current.copy()

    def target_widths(self) -> np.ndarray:
        return self._target.copy()

    def offsets(self) -> np.ndarray:
        return self._offset.copy()

    def moving(self) -> bool:
        """What ``Q`` would answer: True ('+') while the last group move's time has not run out."""
        return self.ms_remaining > 0

    def take_replies(self) -> list[tuple[float, bytes]]:
        """The replies produced since the last call: (time the reply is ready, bytes), oldest first."""
        out, self._replies = self._replies, []
        return out

    def set_digital_input(self, name: str, high: bool) -> None:
        if not high:
            self.latched[name] = True
        self.din[name] = bool(high)

    def set_analog_input(self, name: str, value: int) -> None:
        self.vin[name] = int(value) & 0xFF

    # ------------------------------------------------------------------ time (§4.4)
    def advance(self, now: float) -> int:
        """Run every 20 ms frame due at or before ``now``; returns how many ran."""
        return self._run_frames(now, inclusive=True)

    def feed(self, data: bytes, t: float) -> None:
        """Bytes that have arrived by time ``t``: the frames due before ``t`` run first, then the
        bytes are parsed (a CR among them executes its group at ``t``)."""
        self._run_frames(t, inclusive=False)
        for c in data:
            self._feed_byte(c, t)

    def _run_frames(self, now: float, inclusive: bool) -> int:
        frames = 0
        while self.next_frame < now or (inclusive and self.next_frame == now):
            self._frame()
            self.next_frame += FRAME_S
            frames += 1
            if frames > _MAX_CATCH_UP_FRAMES:
                self.next_frame = now + FRAME_S
        return frames

    def _frame(self) -> None:
        tgt, cur = self._target, self._current
        special = (tgt == 0) | (tgt == PULSE_HIGH)
        eff = np.clip(tgt + self._offset, PULSE_MIN_US, PULSE_MAX_US)
        was_off = (cur == 0) | (cur == PULSE_HIGH)
        d = eff - cur
        step = self._step
        snap = (step <= 0) | (np.abs(d) <= step)
        moved = np.where(snap, eff, cur + np.sign(d) * step)
        new = np.where(special, tgt, np.where(was_off, eff, moved))
        self._current = new
        self.ms_remaining = max(0.0, self.ms_remaining - FRAME_S * 1000)

    # ------------------------------------------------------------------ parser (§4.3)
    def _feed_byte(self, c: int, t: float) -> None:
        while True:
            st = self._state
            if st == 'wait':
                if c == CR:
                    self._execute(t)
                elif c == ESC:
                    self._clear_group()
                elif c in (SP, LF, TAB):
                    pass
                elif c == 0xFF and self.mini_ssc:
                    self._state = 'mini1'
                elif _name_char(c):
                    self._state = 'name'
                    self._name = bytearray([c])
                # digits (and + - .) with no name before them are discarded
                return
            if st == 'name':
                if _name_char(c):
                    self._name.append(c)
                    return
                self._end_name()
                continue                           # the terminator is processed again
            if st == 'number':
                if not self._num_started and c in (SP, TAB):
                    return
                if not self._num_started and c in (0x2B, 0x2D):
                    self._num_sign = -1 if c == 0x2D else 1
                    self._num_started = True
                    return
                if 0x30 <= c <= 0x39:
                    self._num_val = min(65535, self._num_val * 10 + (c - 0x30))
                    self._num_digits = self._num_started = True
                    return
                self._state = 'wait'
                if self._num_digits:
                    self._command(self._num_cmd, self._num_sign * self._num_val)
                continue
            if st == 'mini1':
                self._mini_ch = c
                self._state = 'mini2'
                return
            if st == 'mini2':                        # Mini-SSC II: 0xFF ch pos (§2.7)
                self._state = 'wait'
                ch = self._mini_ch
                if ch < CHANNELS:
                    if c <= 250:
                        w = 500 + c * 8
                        self._target[ch] = self._current[ch] = w
                    else:
                        self._target[ch] = self._current[ch] = 0
                    self._step[ch] = 0
                return

    def _end_name(self) -> None:
        name = self._name.decode('ascii').upper()
        self._state = 'wait'
        if len(name) > 8:
            return                                   # too long: an invalid name
        if name in _NUMBER_COMMANDS:
            self._state = 'number'
            self._num_cmd = name
            self._num_val = 0
            self._num_sign = 1
            self._num_digits = self._num_started = False
        elif name in _PLAIN_COMMANDS:
            self._command(name)
        elif self._is_input_query(name):
            self._command(name)
        # unknown names are ignored silently (there are no error responses)

    def _is_input_query(self, name: str) -> bool:
        ins = INPUTS[self.variant]
        if len(name) == 1 and name in ins:
            return True
        if len(name) == 2 and name[1] == 'L' and name[0] in ins:
            return True
        return len(name) == 2 and name[0] == 'V' and name[1] in ANALOG[self.variant]

    def _set_type(self, kind: int) -> None:
        """Each command kind resets the group's type; the last kind in a line wins (§2.2)."""
        if self._type == kind:
            return
        self._type = kind
        if kind == PULSE:
            self._entries = []
            self._entry_count = 0
            self._group_time = 0                      # why a T before the first servo is lost
        elif kind == QUERY:
            self._query = bytearray()
        elif kind == OFFSET:
            self._pending_offsets = self._offset.copy()
        elif kind == STOP:
            self._stops = []
        elif kind == BANK:
            self._banks = []
        elif kind == REG:
            self._regops = []

    def _store_pulse(self, value: int) -> None:
        if self._chan is None:
            return
        self._set_type(PULSE)
        if value not in (0, PULSE_HIGH):
            value = min(max(value, self.pulse_min), self.pulse_max)
        entry = [self._chan, value, None]
        idx = self._entry_count & 31                  # entry 33 overwrites entry 1
        if idx < len(self._entries):
            self._entries[idx] = entry
        else:
            self._entries.append(entry)
        self._entry_count += 1
        self._last_entry = entry

    def _reply(self, data: bytes) -> None:
        self._set_type(QUERY)
        room = 32 - len(self._query)                  # MAX_QUERY_RESULT_BYTES
        self._query += data[:max(0, room)]

    def _command(self, name: str, n: int = 0) -> None:
        """Apply one parsed command; ``n`` is its number (commands without one ignore it)."""
        if name == '#':
            self._hash = n
            self._chan = n if 0 <= n < CHANNELS else None
        elif name == 'P':
            if n >= 0:
                self._store_pulse(n)
        elif name == 'H':
            self._store_pulse(PULSE_HIGH)
        elif name == 'L':
            self._store_pulse(0)
        elif name == 'S':
            if self._chan is not None and self._type == PULSE and self._entries \
                    and self._last_entry[0] == self._chan and n >= 0:
                self._last_entry[2] = n
        elif name == 'T':
            if n >= 0:
                self._group_time = n
        elif name == 'PO':
            if self._chan is not None:
                self._set_type(OFFSET)
                assert self._pending_offsets is not None
                self._pending_offsets[self._chan] = min(max(n, -127), 127)
        elif name == 'Q':
            self._reply(b'+' if self.ms_remaining > 0 else b'.')
        elif name == 'QP':
            if 0 <= n < CHANNELS:
                w = self._current[n]
                if w and w != PULSE_HIGH and not self.qp_includes_offset:
                    w -= self._offset[n]
                self._reply(bytes([min(255, int(math.floor(w / 10 + 0.5)))]))
            else:
                self._set_type(QUERY)                 # no byte for a channel >= 32
        elif name == 'VER':
            self._reply(self.version.encode('ascii') + b'\r')
        elif name == 'XQ':
            self._reply(b'\x00')                      # hex sequencer: idle
        elif name == 'STOP':
            if 0 <= n < CHANNELS:
                self._set_type(STOP)
                self._stops.append(n)
        elif name == ':':
            if 0 <= self._hash <= 3 and 0 <= n <= 255:
                self._set_type(BANK)
                self._banks.append((self._hash, n))
        elif name == 'R':
            if n >= 0:
                self._set_type(REG)
                self._regops.append(['read', n, None])
        elif name == '=':
            if self._type == REG and self._regops and self._regops[-1][0] == 'read':
                self._regops[-1][0] = 'write'
                self._regops[-1][2] = n
        elif name == 'RDFLT':
            self._set_type(REG)
            self._regops.append(['rdflt', None, None])
        elif len(name) == 2 and name[0] == 'V':
            self._reply(bytes([self.vin[name[1]]]))
        elif len(name) == 2 and name[1] == 'L':
            k = name[0]
            low = self.latched[k] or not self.din[k]
            self.latched[k] = False
            self._reply(b'0' if low else b'1')
        elif len(name) == 1:
            self._reply(b'1' if self.din[name] else b'0')

    # ------------------------------------------------------------------ execute (§4.4)
    def _execute(self, t: float) -> None:
        kind = self._type
        if kind == PULSE:
            self._execute_pulse()
        elif kind == OFFSET:
            assert self._pending_offsets is not None    # set with the OFFSET type
            self._offset = self._pending_offsets.copy()
        elif kind == QUERY:
            self._send(bytes(self._query), t)
        elif kind == STOP:
            for ch in self._stops:
                self._target[ch] = self._current[ch]
                self._step[ch] = 0
        elif kind == BANK:
            for bank, bits in self._banks:
                for i in range(8):
                    ch = bank * 8 + i
                    w = PULSE_HIGH if bits >> i & 1 else 0
                    self._target[ch] = self._current[ch] = w
                    self._step[ch] = 0
        elif kind == REG:
            for op, r, v in self._regops:
                if op == 'read' and r in self.registers:
                    self._send(f'{self.registers[r]}\r'.encode('ascii'), t)
                elif op == 'write' and r in self.registers:
                    self.registers[r] = v
                elif op == 'rdflt':
                    self.registers = register_defaults(self.baud)
                    self._send(b'OK\r', t + self.rdflt_delay_s)
        self._clear_group()

    def _execute_pulse(self) -> None:
        moves = []
        longest = 0.0
        for ch, target, speed in self._entries:
            self._target[ch] = target
            self._step[ch] = 0.0
            if target in (0, PULSE_HIGH):
                continue                                     # output off / high at the next frame
            cur = self._current[ch]
            eff = min(max(target + self._offset[ch], PULSE_MIN_US), PULSE_MAX_US)
            if cur == 0 or cur == PULSE_HIGH:
                self._current[ch] = eff                      # first command: snaps, ignores S and T
                continue
            delta = abs(eff - cur)
            spd = 65535 if speed is None else speed
            t_i = 65535.0 if spd == 0 else min(65535.0, delta * 1000.0 / spd)
            longest = max(longest, t_i)
            moves.append((ch, delta))
        tm = max(float(self._group_time), longest, 1.0)     # ms; all servos arrive together
        for ch, delta in moves:
            self._step[ch] = delta * FRAME_S * 1000.0 / tm   # us per 20 ms frame
        self.ms_remaining = tm

    def _send(self, data: bytes, t: float) -> None:
        if data:
            self._replies.append((t, data))
