"""A real pseudo-terminal for the tigerbug_teleop tests (helper module, not a test file).

``PtyTeleop`` runs teleop_keyboard (found like `ros2 run` finds it) with a pseudo-terminal as
its controlling terminal, stdin, stdout and stderr, the way a terminal emulator would run it:
keys are bytes written to the master side, the screen is what the node writes back, fed into
``ScreenModel`` (a minimal VT100 model: cursor addressing, erase, CR/LF, an 80x24 grid).
"""
from __future__ import annotations

import fcntl
import os
import re
import select
import struct
import subprocess
import sys
import termios
import threading
import time

from tigerbug.ros.ament import find_executable

ROWS, COLS = 24, 80

# What a terminal emulator does before it runs a shell: make the pty the controlling terminal of
# a new session (start_new_session=True does the setsid), then exec the program.
_CONTROLLING_TTY = ('import fcntl, os, sys, termios; fcntl.ioctl(0, termios.TIOCSCTTY, 0); '
                    'os.execv(sys.argv[1], sys.argv[1:])')


class ScreenModel:
    """Enough of a VT100 to render what teleop_keyboard writes, and to notice when it would not
    fit: ``overflow`` is set by a character written past column 80 or a line feed that scrolls
    past row 24."""

    _SEQ = re.compile(r'\x1b\[(\??)([0-9;]*)([A-Za-z])')

    def __init__(self, rows: int = ROWS, cols: int = COLS):
        self.rows, self.cols = rows, cols
        self.grid = [[' '] * cols for _ in range(rows)]
        self.row = self.col = 0
        self.overflow: list[str] = []

    def feed(self, text: str) -> None:
        i = 0
        while i < len(text):
            m = self._SEQ.match(text, i)
            if m:
                self._control(*m.groups())
                i = m.end()
                continue
            ch = text[i]
            i += 1
            if ch == '\r':
                self.col = 0
            elif ch == '\n':
                if self.row == self.rows - 1:
                    self.overflow.append('scrolled past the last row')
                    self.grid = self.grid[1:] + [[' '] * self.cols]
                else:
                    self.row += 1
            elif ch >= ' ':
                if self.col >= self.cols:
                    self.overflow.append(f'row {self.row + 1} longer than {self.cols} columns')
                    continue
                self.grid[self.row][self.col] = ch
                self.col += 1

    def _control(self, private: str, params: str, final: str) -> None:
        if private:                             # ?25l / ?25h: cursor visibility
            return
        nums = [int(p) if p else 0 for p in params.split(';')] if params else []
        if final == 'H':
            r = (nums[0] if nums and nums[0] else 1)
            c = (nums[1] if len(nums) > 1 and nums[1] else 1)
            if r > self.rows or c > self.cols:
                self.overflow.append(f'cursor moved to row {r} column {c}')
            self.row, self.col = min(r, self.rows) - 1, min(c, self.cols) - 1
        elif final == 'J':
            mode = nums[0] if nums else 0
            if mode == 2:
                self.grid = [[' '] * self.cols for _ in range(self.rows)]
            else:                               # cursor to the end of the screen
                self.grid[self.row][self.col:] = [' '] * (self.cols - self.col)
                for r in range(self.row + 1, self.rows):
                    self.grid[r] = [' '] * self.cols
        elif final == 'K':
            self.grid[self.row][self.col:] = [' '] * (self.cols - self.col)

    def lines(self) -> list[str]:
        return [''.join(r).rstrip() for r in self.grid]

    def text(self) -> str:
        return '\n'.join(self.lines())


class PtyTeleop:
    """teleop_keyboard in a pseudo-terminal of 80x24."""

    def __init__(self, env: dict, args: list[str] = ()):
        exe = str(find_executable('tigerbug_teleop', 'teleop_keyboard'))
        self.master, self.slave = os.openpty()
        fcntl.ioctl(self.slave, termios.TIOCSWINSZ, struct.pack('HHHH', ROWS, COLS, 0, 0))
        self.initial = termios.tcgetattr(self.slave)
        self.raw = b''
        self.screen = ScreenModel()
        self._cond = threading.Condition()
        self.proc = subprocess.Popen([sys.executable, '-c', _CONTROLLING_TTY, exe, *args],
                                     stdin=self.slave, stdout=self.slave, stderr=self.slave,
                                     env=env, start_new_session=True)
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        # select() with a timeout, so that hang_up/close can end this thread before they close
        # the master (a read blocked on it would keep the pty open).
        while not self._stop.is_set():
            if not select.select([self.master], [], [], 0.05)[0]:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:                     # EIO: the child side is closed
                data = b''
            with self._cond:
                if not data:
                    break
                self.raw += data
                self.screen.feed(data.decode(errors='replace'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def output(self) -> str:
        with self._cond:
            return self.raw.decode(errors='replace')

    def send(self, keys: bytes) -> None:
        os.write(self.master, keys)

    def wait_for_screen(self, pattern: str, timeout: float = 30.0) -> re.Match:
        """Until the rendered screen matches ``pattern``; AssertionError with the screen if not."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                m = rx.search(self.screen.text())
                if m:
                    return m
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None:
                    raise AssertionError(f'screen never matched {pattern!r} (exit code '
                                         f'{self.proc.poll()}); screen:\n{self.screen.text()}\n'
                                         f'raw output tail: {self.raw[-1500:]!r}')
                self._cond.wait(min(left, 0.2))

    def hang_up(self) -> None:
        """Close the master side, as a terminal emulator does when its window closes."""
        self._stop.set()
        self._reader.join(5)
        os.close(self.master)
        self.master = -1

    def lflag(self) -> int:
        return termios.tcgetattr(self.slave)[3]

    def wait(self, timeout: float = 20.0) -> int:
        return self.proc.wait(timeout)

    def close(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, 9)
            self.proc.wait(5)
        self._stop.set()
        self._reader.join(5)
        for fd in (self.master, self.slave):
            if fd < 0:
                continue
            try:
                os.close(fd)
            except OSError:
                pass
