"""A software SSC-32 behind a pseudo-terminal (docs/ssc32.md §4).

    with Ssc32Emulator(link_path='/tmp/ssc32_emu') as emu:   # or emu.start() ... emu.stop()
        serial.Serial(emu.port, 115200)  ...                   # a driver talks to it as to the board
        emu.pulse_widths()                                     # (32,) current widths in us, 0 = off

What it does like the board (the board's behaviour as docs/ssc32.md §2 describes it):
- a byte-stream parser without line buffer (§4.3): CR executes, ESC cancels, LF/space ignored,
  unknown names ignored silently, numbers saturate at 65535, the last command type in a line wins,
  a T before the first servo is lost, at most 32 entries per group (the 33rd overwrites the first);
- a 20 ms frame clock (§4.4): each servo moves linearly to its target so that all servos of a group
  arrive together after max(T, |delta|*1000/S) ms (§2.3); the first command of an off servo snaps;
- replies as raw bytes without terminator (Q, QP, A..D, VA..VD), VER and register reads end with CR,
  sent 600 us after the CR with 70 us between bytes (§1); the board never echoes;
- the pty's slave is raw (no echo, no CR/LF translation) and stays open in the emulator, so a
  driver can close and reopen the port (§4.1).

Wire time: a pty moves bytes instantly and ignores the baud rate. With ``pace=True`` (default) the
emulator simulates an 8N1 line at ``baud``: each received byte "arrives" 10 bits after the previous
one (a command executes when its CR has arrived), replies are paced the same way, and at most
``host_buffer`` bytes wait for the line (like a USB-serial adapter's buffer) before the emulator
stops reading the pty, so a driver that outruns the line eventually blocks in write().

Fault injection (§4.7): ``brownout()``, ``drop_rx(p)``, ``garble_tx(p)``, ``slow_reply(ms)``,
``pause_rx(bool)``; ``enforce_baud=True`` garbles traffic when the port is opened at another baud.
"""
from __future__ import annotations

import collections
import errno
import math
import os
import random
import select
import termios
import threading
import time
import tty
from typing import Callable

import numpy as np

from .protocol import CHANNELS, FRAME_S, PULSE_HIGH, PULSE_MAX_US, PULSE_MIN_US

CR, ESC, LF, SP, TAB = 0x0D, 0x1B, 0x0A, 0x20, 0x09

# Command names that take a number, and those that do not (ssc32.md §4.3). Anything else is
# ignored silently, as the firmware does.
_NUMBER_COMMANDS = {'#', 'P', 'S', 'T', 'PO', 'QP', 'STOP', 'R', '=', ':'}
_PLAIN_COMMANDS = {'H', 'L', 'Q', 'VER', 'RDFLT', 'XQ'}

NONE, PULSE, OFFSET, QUERY, BANK, STOP, REG = range(7)

VERSIONS = {'ssc32': 'SSC32-V2.03XE', 'ssc32u': 'SSC32-V2.50USB'}
_INPUTS = {'ssc32': 'ABCD', 'ssc32u': 'ABCDEF'}
_ANALOG = {'ssc32': 'ABCD', 'ssc32u': 'ABCDEFGH'}


def _name_char(c: int) -> bool:
    """Command name characters: '!'..'}' except digits and + - . (ssc32.md §2.1)."""
    return 0x21 <= c <= 0x7D and not (0x30 <= c <= 0x39) and c not in (0x2B, 0x2D, 0x2E)


def _register_defaults(baud: int) -> dict[int, int]:
    regs = {0: 0, 1: 600, 2: 70, 3: 0, 4: baud // 10}     # ssc32.md §2.7
    for ch in range(32):
        regs[32 + ch] = 0            # pulse offsets
        regs[64 + ch] = 1500         # initial pulse widths
        regs[96 + ch] = 500          # minimum widths
        regs[128 + ch] = 2500        # maximum widths
        regs[160 + ch] = 65535       # maximum speeds
    return regs


class Ssc32Emulator:
    def __init__(self, link_path: str | None = None, baud: int = 115200, variant: str = 'ssc32',
                 version: str | None = None, *, pace: bool = True, tx_delay_us: float = 600.0,
                 tx_pacing_us: float = 70.0, qp_includes_offset: bool = True,
                 enforce_baud: bool = False, host_buffer: int = 4096, extended_range: bool = True,
                 mini_ssc: bool = True, rdflt_delay_s: float = 1.2, seed: int | None = None,
                 log_limit: int = 1 << 20, line_log: int = 20000):
        if variant not in VERSIONS:
            raise ValueError(f"variant must be one of {', '.join(VERSIONS)}, got {variant!r}")
        self.link_path = link_path
        self.baud = int(baud)
        self.variant = variant
        self.version = version if version is not None else VERSIONS[variant]
        self.pace = pace
        self.tx_delay_us = tx_delay_us
        self.tx_pacing_us = tx_pacing_us
        self.qp_includes_offset = qp_includes_offset
        self.enforce_baud = enforce_baud
        self.host_buffer = host_buffer
        self.mini_ssc = mini_ssc
        self.rdflt_delay_s = rdflt_delay_s
        self.pulse_min, self.pulse_max = (PULSE_MIN_US, PULSE_MAX_US) if extended_range else (750, 2250)
        self._rng = random.Random(seed)
        self._log_limit = log_limit
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._thread: threading.Thread | None = None
        self._stop = False
        self._master = self._slave = -1
        self._wake_r = self._wake_w = -1
        self._slave_name = ''
        # faults
        self._drop_p = 0.0
        self._garble_p = 0.0
        self._reply_delay = 0.0
        self._rx_paused = False
        # logs
        self._received = bytearray()
        self._lines: collections.deque[tuple[float, bytes]] = collections.deque(maxlen=line_log)
        self._line_total = 0
        self._line_buf = bytearray()
        self.rx_bytes = 0
        self.rx_dropped = 0
        self.tx_bytes = 0
        self.brownouts = 0
        # wire simulation
        self._rxq: collections.deque[tuple[float, bytes]] = collections.deque()
        self._rxq_bytes = 0
        self._rx_line_free = 0.0           # when the simulated input line is idle again
        self._txq: collections.deque[tuple[float, int]] = collections.deque()
        self._tx_line_free = 0.0
        self._next_frame = 0.0
        self._power_on()
        self.din = {k: True for k in _INPUTS[variant]}       # pulled up: '1'
        self._latched = {k: False for k in _INPUTS[variant]}
        self.vin = {k: 0 for k in _ANALOG[variant]}
        self.registers = _register_defaults(self.baud)

    # ------------------------------------------------------------------ state
    def _power_on(self) -> None:
        """The board after power-up or a reset: every output off, no move, empty parser (§2.8)."""
        self._target = np.zeros(CHANNELS)
        self._current = np.zeros(CHANNELS)
        self._step = np.zeros(CHANNELS)
        self._offset = np.zeros(CHANNELS)
        self._ms_remaining = 0.0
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

    # ------------------------------------------------------------------ lifecycle
    def start(self) -> 'Ssc32Emulator':
        if self._thread is not None:
            return self
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)                      # no echo, no ICRNL/ONLCR (ssc32.md §4.1)
        attrs = termios.tcgetattr(self._slave)
        speed = getattr(termios, f'B{self.baud}', None)
        if speed is not None:
            attrs[4] = attrs[5] = speed
            termios.tcsetattr(self._slave, termios.TCSANOW, attrs)
        os.set_blocking(self._master, False)
        self._slave_name = os.ttyname(self._slave)
        if self.link_path:
            self._make_link()
        self._wake_r, self._wake_w = os.pipe()
        self._stop = False
        self._next_frame = time.monotonic() + FRAME_S
        self._thread = threading.Thread(target=self._run, name='ssc32-emulator', daemon=True)
        self._thread.start()
        return self

    def _make_link(self) -> None:
        path = self.link_path
        assert path is not None                      # start() links only with a link_path
        if os.path.lexists(path) and not os.path.islink(path):
            raise FileExistsError(f'{path} exists and is not a symlink; not replacing it')
        tmp = f'{path}.{os.getpid()}.tmp'
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(self._slave_name, tmp)
        os.replace(tmp, path)                        # atomic: a driver never sees a half state

    def stop(self) -> None:
        """End the thread, close the pty (a driver on it gets EIO) and remove the symlink."""
        if self._thread is None:
            return
        self._stop = True
        os.write(self._wake_w, b'x')
        self._thread.join(5)
        self._thread = None
        if self.link_path and os.path.islink(self.link_path) and \
                os.readlink(self.link_path) == self._slave_name:
            os.unlink(self.link_path)
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass
        self._master = self._slave = self._wake_r = self._wake_w = -1

    def __enter__(self) -> 'Ssc32Emulator':
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def port(self) -> str:
        """The path a driver opens: the symlink if one was asked for, else the pty slave."""
        if not self._slave_name:
            raise RuntimeError('emulator not started')
        return self.link_path or self._slave_name

    @property
    def running(self) -> bool:
        return self._thread is not None

    # ------------------------------------------------------------------ owner's view
    def pulse_widths(self) -> np.ndarray:
        """(32,) current (interpolated) output width per channel in us; 0 = off, 65535 = high."""
        with self._lock:
            return self._current.copy()

    def target_widths(self) -> np.ndarray:
        with self._lock:
            return self._target.copy()

    def offsets(self) -> np.ndarray:
        with self._lock:
            return self._offset.copy()

    def moving(self) -> bool:
        """What ``Q`` would answer: True ('+') while the last group move's time has not run out."""
        with self._lock:
            return self._ms_remaining > 0

    def ms_remaining(self) -> float:
        with self._lock:
            return self._ms_remaining

    @property
    def received(self) -> bytes:
        """Every byte that has arrived at the board (after simulated wire time), oldest first
        (the last ``log_limit`` bytes)."""
        with self._lock:
            return bytes(self._received)

    def lines(self, since: int = 0) -> list[tuple[float, bytes]]:
        """Lines (up to and including their CR) that arrived: (time.monotonic() of the CR, bytes).
        ``since`` = a ``line_count`` from before, to get only newer lines."""
        with self._lock:
            skip = since - (self._line_total - len(self._lines))
            return list(self._lines)[max(0, skip):]

    @property
    def line_count(self) -> int:
        with self._lock:
            return self._line_total

    def clear_received(self) -> None:
        with self._lock:
            self._received.clear()

    def wait_for(self, predicate: Callable[['Ssc32Emulator'], bool], timeout: float = 5.0) -> bool:
        """Block until ``predicate(self)`` holds (checked whenever input or a frame was processed)."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while not predicate(self):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._changed.wait(min(left, 0.05))
        return True

    def set_digital_input(self, name: str, high: bool) -> None:
        with self._lock:
            if not high:
                self._latched[name] = True
            self.din[name] = bool(high)

    def set_analog_input(self, name: str, value: int) -> None:
        with self._lock:
            self.vin[name] = int(value) & 0xFF

    # ------------------------------------------------------------------ faults (§4.7)
    def brownout(self) -> None:
        """A reset: every output off, no move, parser and pending replies dropped. Nothing is sent."""
        with self._lock:
            self._power_on()
            self._txq.clear()
            self._line_buf.clear()
            self.brownouts += 1

    def drop_rx(self, p: float) -> None:
        """Lose each received byte with probability ``p``."""
        self._drop_p = float(p)

    def garble_tx(self, p: float) -> None:
        """Replace each reply byte by a random one with probability ``p``."""
        self._garble_p = float(p)

    def slow_reply(self, ms: float) -> None:
        """Delay every reply by ``ms`` more."""
        self._reply_delay = ms / 1000.0

    def pause_rx(self, paused: bool = True) -> None:
        """Stop (or resume) reading the pty: a driver's writes back up and finally time out."""
        self._rx_paused = bool(paused)
        if self._wake_w >= 0:
            os.write(self._wake_w, b'x')

    # ------------------------------------------------------------------ the thread
    def _byte_time(self) -> float:
        return 10.0 / self.baud

    def _baud_mismatch(self) -> bool:
        if not self.enforce_baud:
            return False
        try:
            speed = termios.tcgetattr(self._slave)[5]
        except termios.error:
            return False
        return speed != getattr(termios, f'B{self.baud}', speed)

    def _run(self) -> None:
        while not self._stop:
            now = time.monotonic()
            with self._lock:
                deadline = self._next_frame
                if self._rxq:
                    deadline = min(deadline, self._rxq[0][0])
                if self._txq:
                    deadline = min(deadline, self._txq[0][0])
                reading = not self._rx_paused and self._rxq_bytes < self.host_buffer
            fds = [self._wake_r] + ([self._master] if reading else [])
            try:
                ready, _, _ = select.select(fds, [], [], max(0.0, deadline - now))
            except InterruptedError:
                continue
            if self._stop:
                break
            if self._wake_r in ready:
                os.read(self._wake_r, 64)
            if self._master in ready:
                self._read_master()
            self._process_due(time.monotonic())

    def _read_master(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except BlockingIOError:
            return
        except OSError as exc:        # EIO: no slave (cannot happen while we hold it open)
            if exc.errno != errno.EIO:
                raise
            time.sleep(0.01)
            return
        if not data:
            return
        now = time.monotonic()
        if self._baud_mismatch():     # wrong baud on the driver's side: the board reads noise
            data = bytes(self._rng.randrange(256) for _ in data)
        with self._lock:
            if not self.pace:
                self._rxq.append((now, data))
                self._rxq_bytes += len(data)
                return
            # Simulated wire: byte i finishes arriving 10 bits after byte i-1 (or after `now`).
            # Split at CR/ESC so that a line executes when its CR has arrived.
            bt = self._byte_time()
            t = max(now, self._rx_line_free)
            start = 0
            for i, c in enumerate(data):
                if c in (CR, ESC) or i == len(data) - 1:
                    seg = data[start:i + 1]
                    t_end = t + len(seg) * bt
                    self._rxq.append((t_end, seg))
                    self._rxq_bytes += len(seg)
                    t = t_end
                    start = i + 1
            self._rx_line_free = t

    def _process_due(self, now: float) -> None:
        with self._lock:
            progressed = False
            # input segments and frames in time order
            frames = 0
            while True:
                t_rx = self._rxq[0][0] if self._rxq else math.inf
                if min(t_rx, self._next_frame) > now:
                    break
                if t_rx <= self._next_frame:
                    t, seg = self._rxq.popleft()
                    self._rxq_bytes -= len(seg)
                    for c in seg:
                        self._feed(c, t)
                else:
                    self._frame()
                    self._next_frame += FRAME_S
                    frames += 1
                    if frames > 500:                      # the process was stopped for a while
                        self._next_frame = now + FRAME_S
                progressed = True
            # replies whose byte time has come
            out = bytearray()
            while self._txq and self._txq[0][0] <= now:
                out.append(self._txq.popleft()[1])
            if progressed:
                self._changed.notify_all()
        if out:
            try:
                os.write(self._master, bytes(out))
                self.tx_bytes += len(out)
            except (BlockingIOError, OSError):
                pass              # nobody reads the port and its buffer is full: bytes lost

    # ------------------------------------------------------------------ frame clock (§4.4)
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
        self._ms_remaining = max(0.0, self._ms_remaining - FRAME_S * 1000)

    # ------------------------------------------------------------------ parser (§4.3)
    def _feed(self, c: int, t: float) -> None:
        if self._drop_p and self._rng.random() < self._drop_p:
            self.rx_dropped += 1
            return
        self.rx_bytes += 1
        self._received.append(c)
        if len(self._received) > self._log_limit:
            del self._received[:len(self._received) - self._log_limit]
        self._line_buf.append(c)
        if c == CR:
            self._lines.append((t, bytes(self._line_buf)))
            self._line_total += 1
            self._line_buf.clear()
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
        ins = _INPUTS[self.variant]
        if len(name) == 1 and name in ins:
            return True
        if len(name) == 2 and name[1] == 'L' and name[0] in ins:
            return True
        return len(name) == 2 and name[0] == 'V' and name[1] in _ANALOG[self.variant]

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
            self._reply(b'+' if self._ms_remaining > 0 else b'.')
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
            low = self._latched[k] or not self.din[k]
            self._latched[k] = False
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
                    self.registers = _register_defaults(self.baud)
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
        self._ms_remaining = tm

    def _send(self, data: bytes, t: float) -> None:
        """Queue a reply: first byte 600 us after the CR, 70 us between bytes (§1)."""
        if not data:
            return
        if self._baud_mismatch():
            data = bytes(self._rng.randrange(256) for _ in data)
        if self._garble_p:
            data = bytes(self._rng.randrange(256) if self._rng.random() < self._garble_p else b
                         for b in data)
        if not self.pace:
            when = t + self._reply_delay
            for b in data:
                self._txq.append((when, b))
            return
        bt = self._byte_time()
        when = max(t + self.tx_delay_us * 1e-6 + self._reply_delay, self._tx_line_free)
        for i, b in enumerate(data):
            when += bt + (self.tx_pacing_us * 1e-6 if i else 0.0)
            self._txq.append((when, b))
        self._tx_line_free = when
