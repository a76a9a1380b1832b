"""A software SSC-32 behind a pseudo-terminal (docs/ssc32.md §4): the transport around the firmware.

    with Ssc32Emulator(link_path='/tmp/ssc32_emu') as emu:   # or emu.start() ... emu.stop()
        serial.Serial(emu.port, 115200)  ...                   # a driver talks to it as to the board
        emu.pulse_widths()                                     # (32,) current widths in us, 0 = off

Three parts: the board's behaviour is the pure, clock-injected firmware model
(``firmware.Ssc32Firmware``: parser, group moves with S/T, frame clock, replies); this module is the
transport (the pty, its thread, the simulated wire, the logs a test looks at) and feeds the
firmware with ``time.monotonic()``; ``faults.FaultInjector`` is what the fault injection does to
the bytes.

The pty's slave is raw (no echo, no CR/LF translation) and stays open in the emulator, so a driver
can close and reopen the port (§4.1). The board never echoes.

Wire time: a pty moves bytes instantly and ignores the baud rate. With ``pace=True`` (default) the
emulator simulates an 8N1 line at ``baud``: each received byte "arrives" 10 bits after the previous
one (a command executes when its CR has arrived), replies leave 600 us after the CR with 70 us
between bytes (§1) and are paced the same way, and at most ``host_buffer`` bytes wait for the line
(like a USB-serial adapter's buffer) before the emulator stops reading the pty, so a driver that
outruns the line eventually blocks in write().

Fault injection (§4.7): ``brownout()``, ``drop_rx(p)``, ``garble_tx(p)``, ``slow_reply(ms)``,
``pause_rx(bool)``; ``enforce_baud=True`` garbles traffic when the port is opened at another baud.
"""
from __future__ import annotations

import collections
import errno
import os
import select
import termios
import threading
import time
import tty
from typing import Callable

import numpy as np

from .faults import FaultInjector
from .firmware import CR, ESC, VERSIONS, Ssc32Firmware
from .protocol import FRAME_S

__all__ = ['Ssc32Emulator', 'VERSIONS']


class Ssc32Emulator:
    def __init__(self, link_path: str | None = None, baud: int = 115200, variant: str = 'ssc32',
                 version: str | None = None, *, pace: bool = True, tx_delay_us: float = 600.0,
                 tx_pacing_us: float = 70.0, qp_includes_offset: bool = True,
                 enforce_baud: bool = False, host_buffer: int = 4096, extended_range: bool = True,
                 mini_ssc: bool = True, rdflt_delay_s: float = 1.2, seed: int | None = None,
                 log_limit: int = 1 << 20, line_log: int = 20000):
        self.firmware = Ssc32Firmware(baud=baud, variant=variant, version=version,
                                      qp_includes_offset=qp_includes_offset,
                                      extended_range=extended_range, mini_ssc=mini_ssc,
                                      rdflt_delay_s=rdflt_delay_s, start=time.monotonic())
        self.faults = FaultInjector(seed)
        self.link_path = link_path
        self.baud = int(baud)
        self.variant = variant
        self.version = self.firmware.version
        self.pace = pace
        self.tx_delay_us = tx_delay_us
        self.tx_pacing_us = tx_pacing_us
        self.enforce_baud = enforce_baud
        self.host_buffer = host_buffer
        self._log_limit = log_limit
        self._lock = threading.RLock()
        self._changed = threading.Condition(self._lock)
        self._thread: threading.Thread | None = None
        self._stop = False
        self._master = self._slave = -1
        self._wake_r = self._wake_w = -1
        self._slave_name = ''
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
        self.firmware.next_frame = time.monotonic() + FRAME_S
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
            return self.firmware.pulse_widths()

    def target_widths(self) -> np.ndarray:
        with self._lock:
            return self.firmware.target_widths()

    def offsets(self) -> np.ndarray:
        with self._lock:
            return self.firmware.offsets()

    def moving(self) -> bool:
        """What ``Q`` would answer: True ('+') while the last group move's time has not run out."""
        with self._lock:
            return self.firmware.moving()

    def ms_remaining(self) -> float:
        with self._lock:
            return self.firmware.ms_remaining

    @property
    def din(self) -> dict[str, bool]:
        return self.firmware.din

    @property
    def vin(self) -> dict[str, int]:
        return self.firmware.vin

    @property
    def registers(self) -> dict[int, int]:
        return self.firmware.registers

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
            self.firmware.set_digital_input(name, high)

    def set_analog_input(self, name: str, value: int) -> None:
        with self._lock:
            self.firmware.set_analog_input(name, value)

    # ------------------------------------------------------------------ faults (§4.7)
    def brownout(self) -> None:
        """A reset: every output off, no move, parser and pending replies dropped. Nothing is sent."""
        with self._lock:
            self.firmware.reset()
            self._txq.clear()
            self._line_buf.clear()
            self.brownouts += 1

    def drop_rx(self, p: float) -> None:
        """Lose each received byte with probability ``p``."""
        self.faults.drop_p = float(p)

    def garble_tx(self, p: float) -> None:
        """Replace each reply byte by a random one with probability ``p``."""
        self.faults.garble_p = float(p)

    def slow_reply(self, ms: float) -> None:
        """Delay every reply by ``ms`` more."""
        self.faults.reply_delay_s = ms / 1000.0

    def pause_rx(self, paused: bool = True) -> None:
        """Stop (or resume) reading the pty: a driver's writes back up and finally time out."""
        self.faults.rx_paused = bool(paused)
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
                deadline = self.firmware.next_frame
                if self._rxq:
                    deadline = min(deadline, self._rxq[0][0])
                if self._txq:
                    deadline = min(deadline, self._txq[0][0])
                reading = not self.faults.rx_paused and self._rxq_bytes < self.host_buffer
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
            data = self.faults.noise(data)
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
        fw = self.firmware
        with self._lock:
            progressed = False
            # input segments in time order; the firmware runs the frames due before each
            while self._rxq and self._rxq[0][0] <= now:
                t, seg = self._rxq.popleft()
                self._rxq_bytes -= len(seg)
                seg, lost = self.faults.drop(seg)
                self.rx_dropped += lost
                self._log(seg, t)
                fw.feed(seg, t)
                progressed = True
            if fw.advance(now):
                progressed = True
            for t, data in fw.take_replies():
                self._send(data, t)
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

    def _log(self, seg: bytes, t: float) -> None:
        """Keep what arrived: the bytes (the last ``log_limit``) and each line with its CR's time."""
        self.rx_bytes += len(seg)
        self._received += seg
        if len(self._received) > self._log_limit:
            del self._received[:len(self._received) - self._log_limit]
        start = 0
        while (i := seg.find(b'\r', start)) >= 0:
            self._line_buf += seg[start:i + 1]
            self._lines.append((t, bytes(self._line_buf)))
            self._line_total += 1
            self._line_buf.clear()
            start = i + 1
        self._line_buf += seg[start:]

    def _send(self, data: bytes, t: float) -> None:
        """Put a reply on the wire: first byte 600 us after the CR, 70 us between bytes (§1)."""
        if self._baud_mismatch():
            data = self.faults.noise(data)
        data = self.faults.garble(data)
        if not self.pace:
            when = t + self.faults.reply_delay_s
            for b in data:
                self._txq.append((when, b))
            return
        bt = self._byte_time()
        when = max(t + self.tx_delay_us * 1e-6 + self.faults.reply_delay_s, self._tx_line_free)
        for i, b in enumerate(data):
            when += bt + (self.tx_pacing_us * 1e-6 if i else 0.0)
            self._txq.append((when, b))
        self._tx_line_free = when
