"""`tigerbug calibrate` typed at in a pseudo-terminal against the SSC-32 emulator on another pty:
only the selected servo moves, nudges reach the board, centre/min/max/direction are set, an unsafe
value is refused with the reason, saving writes a calibration the driver loads and shows every
value it replaced; quitting with unsaved changes asks first."""
import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import tigerbug
from tigerbug.ssc32.calibration import Calibration
from tigerbug.ssc32.emulator import Ssc32Emulator

SHIPPED = Path(__file__).resolve().parents[2] / 'tigerbug_driver' / 'config' / 'calibration.yaml'


class Pty:
    def __init__(self, args, env):
        self.master, slave = pty.openpty()
        self.proc = subprocess.Popen(args, stdin=slave, stdout=slave, stderr=slave, env=env, close_fds=True)
        os.close(slave)
        self.text = ''

    def expect(self, needle, timeout=20.0, start=0):
        """Wait until ``needle`` appears in the output after ``start``; returns its end."""
        deadline = time.monotonic() + timeout
        while needle not in self.text[start:]:
            left = deadline - time.monotonic()
            assert left > 0, f'{needle!r} not seen; got:\n{self.text[start:]}'
            r, _, _ = select.select([self.master], [], [], min(left, 0.2))
            if r:
                try:
                    self.text += os.read(self.master, 4096).decode(errors='replace')
                except OSError:
                    pass
        return self.text.index(needle, start) + len(needle)

    def send(self, line, prompt='leg1_hip> '):
        """Type a line; returns what was printed between its echo and the next prompt."""
        n = len(self.text)
        os.write(self.master, (line + '\n').encode())
        echoed = self.expect(line + '\r\n', start=n)
        end = self.expect(prompt, start=echoed)
        return self.text[echoed:end]


def test_calibrate_one_servo_in_a_pty(tmp_path):
    out = tmp_path / 'cal.yaml'
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(Path(tigerbug.__file__).parents[1]),
                                                        os.environ.get('PYTHONPATH', '')]))
    with Ssc32Emulator(link_path=str(tmp_path / 'ssc32')) as emu:
        term = Pty([sys.executable, '-m', 'tigerbug.cli', 'calibrate', '--port', str(tmp_path / 'ssc32'),
                    '--calibration', str(SHIPPED), '-o', str(out)], env)
        try:
            term.expect('leg1_hip> ')
            assert 'only the selected servo moves' in term.text
            ch = 0                                         # leg1_hip: channel 0 (Table B1)
            term.send('go 0')
            assert emu.wait_for(lambda e: e.pulse_widths()[ch] == 1500, 5)
            term.send('+ 12')
            assert emu.wait_for(lambda e: e.pulse_widths()[ch] == 1512, 5)
            assert [w for i, w in enumerate(emu.pulse_widths()) if i != ch and w] == []   # nothing else moved
            assert 'centre_us 1512' in term.send('centre')
            term.send('- 380')                             # 1132 us
            assert 'min_us 1132' in term.send('min')
            term.send('go 0')
            reply = term.send('+ 500')                     # 2012: the standing pose is at 1512, fine
            assert 'max_us 2012' in term.send('max')
            # an unsafe value is refused with the reason: max below the centre (the standing pose)
            term.send('go 0')
            term.send('- 100')
            reply = term.send('max')
            assert 'refused' in reply and 'centre_us 1512 is outside min_us..max_us (1132..1412)' in reply
            # direction: at +0.2 rad, "n" flips it
            reply = term.send('dir')
            assert 'turn the positive way' in reply
            assert 'direction -1' in term.send('n')
            reply = term.send('save')
            assert f'wrote {out}' in reply
            for change in ('leg1_hip: centre_us 1500 -> 1512', 'leg1_hip: min_us 1050 -> 1132',
                           'leg1_hip: max_us 1950 -> 2012', 'leg1_hip: direction 1 -> -1'):
                assert change in reply, reply
            assert 'leg1_knee: channel 1' in term.send('next', prompt='leg1_knee> ')
            assert emu.wait_for(lambda e: e.pulse_widths()[ch] == 0, 5)      # the one left is off
            term.send('+', prompt='leg1_knee> ')
            term.send('centre', prompt='leg1_knee> ')      # an unsaved change, then quit: asked
            os.write(term.master, b'quit\n')
            term.expect('unsaved changes: save them?')
            os.write(term.master, b'n\n')
            assert term.proc.wait(20) == 0, term.text
        finally:
            if term.proc.poll() is None:
                term.proc.kill()
            os.close(term.master)
    cal = Calibration.load(out)                            # what ssc32_driver loads
    j = cal.joint('leg1_hip')
    assert (j.centre_us, j.min_us, j.max_us, j.direction, j.offset_us) == (1512, 1132, 2012, -1, 0)
    assert cal.joint('leg1_knee') == Calibration.load(SHIPPED).joint('leg1_knee')    # not saved
