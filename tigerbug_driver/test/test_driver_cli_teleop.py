"""`tigerbug up --sim --teleop` on a real pseudo-terminal, as a user runs it in a terminal.

The command gets a pty as controlling terminal, stdin and stdout (what a terminal emulator does).
teleop_keyboard runs in the foreground on it; the other nodes' output goes only to the log file
while it does. Holding 'i' walks the virtual robot forward (cmd_vel, odom moves); 'q' quits the
teleop, which stops the whole graph cleanly, and the terminal is left in its normal mode.
"""
import fcntl
import os
import pty
import re
import select
import shutil
import struct
import subprocess
import sys
import termios
import threading
import time

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from tigerbug_msgs.msg import GaitState

from tigerbug_testing import ros_domain, ros_probe  # noqa: F401

CONTROLLING_TTY = ('import fcntl, os, sys, termios; fcntl.ioctl(0, termios.TIOCSCTTY, 0); '
                   'os.execv(sys.argv[1], sys.argv[1:])')


class Terminal:
    """The master side of a pty running a command; everything it printed in ``text``."""

    def __init__(self, cmd, env, rows=40, cols=160):
        self.master, self.slave = pty.openpty()
        fcntl.ioctl(self.slave, termios.TIOCSWINSZ, struct.pack('HHHH', rows, cols, 0, 0))
        self.proc = subprocess.Popen([sys.executable, '-c', CONTROLLING_TTY, *cmd], stdin=self.slave,
                                     stdout=self.slave, stderr=self.slave, start_new_session=True, env=env)
        self._chunks = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while not self._stop.is_set():
            r, _, _ = select.select([self.master], [], [], 0.1)
            if r:
                try:
                    data = os.read(self.master, 65536)
                except OSError:
                    return
                if not data:
                    return
                with self._lock:
                    self._chunks.append(data.decode('utf-8', 'replace'))

    @property
    def text(self):
        with self._lock:
            return ''.join(self._chunks)

    def wait_for(self, pattern, timeout=60):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = re.search(pattern, self.text)
            if m:
                return m
            time.sleep(0.05)
        raise AssertionError(f'no {pattern!r} on the terminal; it shows:\n{self.text[-4000:]}')

    def type(self, keys):
        os.write(self.master, keys.encode())

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)
        # Stop the reader before closing its fd: a reused fd number would make it read (and
        # consume) whatever file the test opens next.
        self._stop.set()
        self._reader.join(5)
        os.close(self.master)
        os.close(self.slave)


def test_up_teleop_drives_the_virtual_robot_from_the_keyboard_and_q_stops_everything(ros_domain, ros_probe,
                                                                                    tmp_path):
    exe = shutil.which('tigerbug')
    assert exe, 'the tigerbug command is not on PATH (source install/setup.bash)'
    log = tmp_path / 'nodes.log'
    term = Terminal([exe, 'up', '--sim', '--teleop', '--log', str(log)], env=ros_domain.env())
    try:
        gait = ros_probe.subscribe(GaitState, 'gait_state')
        odom = ros_probe.subscribe(Odometry, 'ground_truth/odom')
        cmd = ros_probe.subscribe(Twist, 'cmd_vel')
        term.wait_for(r'TigerBug teleop_keyboard')
        assert ros_probe.wait_for(lambda: gait and gait[-1].state in ('standing', 'walking') and odom, 60), \
            log.read_text()
        x0 = odom[-1].pose.pose.position.x
        deadline = time.monotonic() + 4.0
        while time.monotonic() < deadline:          # hold 'i' (walk forward; key repeat)
            term.type('i')
            ros_probe.spin_for(0.08)
        ros_probe.spin_for(1.0)
        assert any(m.linear.x > 0.0 for m in cmd), 'no forward cmd_vel from the keys'
        x1 = odom[-1].pose.pose.position.x
        assert x1 - x0 > 0.02, f'odom moved {x1 - x0:.4f} m'
        term.type('q')
        assert term.proc.wait(30) == 0, term.text[-3000:]
        term.wait_for(r'all 5 running nodes stopped cleanly', timeout=10)
        # The terminal is back in its normal (cooked) mode.
        lflag = termios.tcgetattr(term.slave)[3]
        assert lflag & termios.ICANON and lflag & termios.ECHO
    finally:
        term.close()
    text = term.text
    screen = text[text.index('TigerBug teleop_keyboard'):text.index('teleop_keyboard finished')]
    assert '[gait_controller]' not in screen and '[virtual_tigerbug]' not in screen   # the screen stayed clean
    logged = log.read_text()
    for name in ('gait_controller', 'ssc32_driver', 'virtual_tigerbug', 'posture_controller'):
        assert re.search(rf'^\[{name}\]\s+\S', logged, re.M), name
        assert f'{name} stopped: exit status 0' in text
