"""The terminal side of the keyboard teleop (ROS-free): raw mode, key decoding, an in-place screen.

``RawTerminal`` puts a terminal in raw mode (no echo, no line buffering, no signals: Ctrl-C
arrives as the byte 0x03) and puts the saved settings back when the ``with`` block ends, however
it ends. ``split_keys`` turns the bytes of one read into keys (cursor keys arrive as escape
sequences). ``Screen`` redraws only the status lines that changed, with ANSI cursor addressing.
"""
from __future__ import annotations

import os
import termios
import tty

CSI = '\x1b['

# Escape sequences of the cursor keys (CSI and SS3 forms, as xterm sends them).
ESCAPE_KEYS = {
    b'\x1b[A': 'up', b'\x1b[B': 'down', b'\x1b[C': 'right', b'\x1b[D': 'left',
    b'\x1bOA': 'up', b'\x1bOB': 'down', b'\x1bOC': 'right', b'\x1bOD': 'left',
}


class NotATerminal(RuntimeError):
    pass


def split_keys(data: bytes) -> list[str]:
    """The keys in one read: ASCII characters as themselves, cursor keys as 'up'/'down'/'left'/
    'right', any other escape sequence, a lone ESC or a non-ASCII character as 'unknown'."""
    keys: list[str] = []
    i, n = 0, len(data)
    while i < n:
        b = data[i]
        if b == 0x1b and i + 1 < n and data[i + 1] in b'[O':
            j = i + 2
            while j < n and not 0x40 <= data[j] <= 0x7e:    # parameter bytes up to the final byte
                j += 1
            keys.append(ESCAPE_KEYS.get(bytes(data[i:j + 1]), 'unknown'))
            i = j + 1
        elif b < 0x80 and b != 0x1b:
            keys.append(chr(b))
            i += 1
        else:                                   # ESC alone, or a UTF-8 lead byte and its tail
            j = i + 1
            while j < n and 0x80 <= data[j] < 0xc0:
                j += 1
            keys.append('unknown')
            i = j
    return keys


class RawTerminal:
    """``with RawTerminal(fd) as term:`` raw mode inside, the saved settings restored after."""

    def __init__(self, fd: int):
        if not os.isatty(fd):
            raise NotATerminal(f'file descriptor {fd} is not a terminal')
        self.fd = fd
        self.saved = termios.tcgetattr(fd)

    def __enter__(self) -> 'RawTerminal':
        tty.setraw(self.fd, termios.TCSANOW)
        return self

    def restore(self) -> None:
        """Put the saved settings back (safe to call twice; a vanished terminal is ignored)."""
        try:
            termios.tcsetattr(self.fd, termios.TCSAFLUSH, self.saved)
        except (termios.error, OSError):
            pass

    def __exit__(self, *exc) -> None:
        self.restore()

    def read(self, limit: int = 64) -> bytes:
        """What is waiting on the terminal (b'' means it closed)."""
        try:
            return os.read(self.fd, limit)
        except OSError:                         # EIO: the other side of a pty went away
            return b''


class Screen:
    """A static header (the key map) and status lines below it, updated in place.

    In raw mode the terminal does no output processing, so lines end with CR LF explicitly."""

    def __init__(self, write, header: list[str], status_row: int):
        self._write = write
        self._header = header
        self._row = status_row                  # 1-based row of the first status line
        self._shown: list[str | None] = []

    def start(self, header: list[str] | None = None) -> None:
        """Clear the screen and draw the header (a new one if given; same number of lines)."""
        if header is not None:
            self._header = header
        out = [CSI + '?25l', CSI + '2J', CSI + 'H']        # hide the cursor, clear, home
        out += [line + '\r\n' for line in self._header]
        self._write(''.join(out))
        self._shown = []

    def update(self, lines: list[str]) -> None:
        out = []
        for i, line in enumerate(lines):
            if i < len(self._shown) and self._shown[i] == line:
                continue
            out.append(f'{CSI}{self._row + i};1H{line}{CSI}K')
        if len(lines) < len(self._shown):
            out.append(f'{CSI}{self._row + len(lines)};1H{CSI}J')
        self._shown = list(lines)
        if out:
            self._write(''.join(out))

    def finish(self, farewell: str = '') -> None:
        """Leave the cursor below the status lines, visible again."""
        row = self._row + len(self._shown)
        self._write(f'{CSI}{row};1H{CSI}J{CSI}?25h' + (farewell + '\r\n' if farewell else ''))
