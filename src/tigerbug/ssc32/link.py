"""One serial connection to an SSC-32 (pyserial), owned by one thread.

Connect sequence (ssc32.md §3.1): open 8N1 without flow control, settle 100 ms, drop stale
input, send ESC CR (cancels a half-sent line a previous process may have left), then ``VER`` and
read up to CR; the reply must start with ``SSC32``. The link keeps account of the line's time
(``line_free_at``: when the last byte written will have left at 10 bits per byte), so that the
driver never writes faster than the line carries and nothing stale queues up in the OS buffers.
"""
from __future__ import annotations

import os
import time

import serial

from . import protocol as p


class LinkError(Exception):
    """The port is missing, went away, timed out, or the board answers garbage."""


class Ssc32Link:
    def __init__(self, port: str, baud: int = 115200, write_timeout: float = 0.5,
                 require_version: bool = True, settle_s: float = 0.1):
        self.port = port
        self.baud = int(baud)
        self.write_timeout = write_timeout
        self.require_version = require_version
        self.settle_s = settle_s
        self.version = ''
        self.line_free_at = 0.0            # time.monotonic() when the output line is idle
        self.bytes_written = 0
        self._ser: serial.Serial | None = None
        self._identity: tuple[int, int] | None = None

    @property
    def is_open(self) -> bool:
        return self._ser is not None

    def open(self) -> str:
        """Open and identify the board; returns the VER string. LinkError if that fails."""
        self.close()
        try:
            ser = serial.Serial(self.port, self.baud, bytesize=8, parity='N', stopbits=1,
                                timeout=0.05, write_timeout=self.write_timeout, exclusive=True,
                                xonxoff=False, rtscts=False, dsrdtr=False)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f'cannot open {self.port}: {_reason(exc)}') from exc
        self._ser = ser
        try:
            st = os.fstat(ser.fileno())
            self._identity = (st.st_rdev, st.st_ino)
            time.sleep(self.settle_s)
            ser.reset_output_buffer()
            ser.reset_input_buffer()
            self.line_free_at = time.monotonic()
            self.write(p.CANCEL_LINE)
            version = None
            reply = b''
            for _ in range(2):                  # the first reply may be lost to a half-read line
                reply = self.query_line(p.QUERY_VERSION, timeout=0.2)
                version = p.decode_version(reply)
                if version:
                    break
            if version is None:
                if self.require_version:
                    what = f'garbage {reply[:40]!r}' if reply else 'no reply'
                    raise LinkError(f'VER on {self.port}: {what} (wrong baud rate, board unpowered, '
                                    f'or not an SSC-32?)')
                version = reply.decode('ascii', 'replace').strip() or '(no VER reply)'
            self.version = version
            return version
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        if self._ser is not None:
            try:
                self._ser.close()
            except (serial.SerialException, OSError):
                pass
        self._ser = None
        self._identity = None

    def vanished(self) -> bool:
        """True if the port path is gone or now names another device (USB re-plug, new pty)."""
        if self._ser is None:
            return True
        try:
            st = os.stat(self.port)
        except OSError:
            return True
        return (st.st_rdev, st.st_ino) != self._identity

    def _port(self) -> serial.Serial:
        if self._ser is None:
            raise LinkError('port not open')
        return self._ser

    def write(self, data: bytes) -> None:
        """Write one command line (or a few) in one write(); account its wire time."""
        ser = self._port()
        try:
            n = ser.write(data)
        except serial.SerialTimeoutException as exc:
            raise LinkError(f'write timeout on {self.port} ({self.write_timeout} s): '
                            'the port does not take bytes') from exc
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f'write to {self.port} failed: {_reason(exc)}') from exc
        if n is not None and n != len(data):
            raise LinkError(f'short write to {self.port}: {n} of {len(data)} bytes')
        now = time.monotonic()
        self.line_free_at = max(now, self.line_free_at) + p.wire_time(len(data), self.baud)
        self.bytes_written += len(data)

    def _read(self, n: int, timeout: float, until: bytes | None = None) -> bytes:
        ser = self._port()
        try:
            ser.timeout = timeout
            if until is not None:
                return ser.read_until(until, n)
            return ser.read(n)
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f'read from {self.port} failed: {_reason(exc)}') from exc

    def _expected(self, cmd: bytes, nreply: int) -> float:
        """Seconds from now until a reply of ``nreply`` bytes to ``cmd`` should be complete."""
        wait_line = max(0.0, self.line_free_at - time.monotonic())
        return wait_line + p.wire_time(len(cmd), self.baud) + p.reply_time(nreply, self.baud)

    def query(self, cmd: bytes, nreply: int, timeout: float | None = None) -> bytes:
        """Send a query line and read exactly ``nreply`` raw bytes (or fewer on timeout).
        Stale input is dropped first, so a late reply cannot shift later answers (§2.6)."""
        ser = self._port()
        try:
            ser.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f'{self.port}: {_reason(exc)}') from exc
        if timeout is None:
            timeout = 0.2 + 2 * self._expected(cmd, nreply)     # generous: a loaded host
        self.write(cmd)
        reply = self._read(nreply, timeout)
        self.line_free_at = max(self.line_free_at, time.monotonic())
        return reply

    def send_query(self, cmd: bytes) -> None:
        """Drop stale input, then send a query line; collect the reply with ``read_available``."""
        ser = self._port()
        try:
            ser.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f'{self.port}: {_reason(exc)}') from exc
        self.write(cmd)

    def read_available(self) -> bytes:
        """Whatever bytes have arrived, without waiting."""
        ser = self._port()
        try:
            n = ser.in_waiting
            if not n:
                return b''
            ser.timeout = 0
            return ser.read(n)
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f'read from {self.port} failed: {_reason(exc)}') from exc

    def query_line(self, cmd: bytes, timeout: float = 0.2, limit: int = 64) -> bytes:
        """Send a query whose reply ends with CR (VER, R<n>) and read up to the CR."""
        ser = self._port()
        try:
            ser.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise LinkError(f'{self.port}: {_reason(exc)}') from exc
        timeout += self._expected(cmd, limit)
        self.write(cmd)
        return self._read(limit, timeout, until=p.CR)


def _reason(exc: BaseException) -> str:
    text = str(exc)
    if isinstance(exc, serial.SerialException) and exc.__cause__ is not None:
        text = str(exc.__cause__) or text
    return text or type(exc).__name__
